/*
 * LD_PRELOAD shim that drops a fraction of outgoing UDP datagrams, for the fault
 * tests (tests/python/test_loss.py): netem and iptables do not exist here.
 *
 *   cc -shared -fPIC -O2 -o drop_datagrams.so drop_datagrams.c -ldl
 *   HGQ_DROP_RATE=0.3 HGQ_DROP_SEED=7 LD_PRELOAD=./drop_datagrams.so target/release/auv_sim ...
 *
 * sendto(), sendmsg() and sendmmsg() on UDP sockets (AF_INET / AF_INET6,
 * SOCK_DGRAM) report success for a dropped datagram without sending it (as a lossy
 * network would). Every other socket passes through untouched: TCP, Unix datagram
 * sockets and, above all, netlink (AF_NETLINK is SOCK_DGRAM too). RustDDS lists the
 * host's interfaces over netlink (the netdev crate) when it creates a participant
 * and every endpoint; a dropped netlink request makes netdev wait 2 s and then
 * return no interface, so the endpoint is announced without a locator. No network
 * loses a process's requests to its own kernel, so those are not part of the fault.
 * The count of sent and dropped UDP datagrams is written to stderr at exit.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/types.h>

static double rate = -1.0;
static _Atomic uint64_t state = 0;
static _Atomic uint64_t sent = 0, dropped = 0;

static void report(void) {
    fprintf(stderr, "drop_datagrams: rate %.3f, %llu sent, %llu dropped\n", rate,
            (unsigned long long)sent, (unsigned long long)dropped);
}

static void init(void) {
    if (rate >= 0.0) return;
    const char *r = getenv("HGQ_DROP_RATE");
    const char *s = getenv("HGQ_DROP_SEED");
    double v = r ? atof(r) : 0.0;
    rate = v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v);
    atomic_store(&state, (s ? strtoull(s, NULL, 10) : 1) * 0x9E3779B97F4A7C15ull | 1);
    atexit(report);
}

/* splitmix64 on a shared atomic counter: thread-safe, seeded, no libc rand(). */
static int drop_one(void) {
    init();
    uint64_t z = atomic_fetch_add(&state, 0x9E3779B97F4A7C15ull) + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    int d = (double)(z >> 11) / 9007199254740992.0 < rate;
    atomic_fetch_add(d ? &dropped : &sent, 1);
    return d;
}

/* A UDP socket: an IPv4 or IPv6 datagram socket (not netlink, not Unix). */
static int is_datagram(int fd) {
    int type = 0, domain = 0;
    socklen_t len = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) return 0;
    len = sizeof domain;
    if (getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &len) != 0) return 0;
    return domain == AF_INET || domain == AF_INET6;
}

ssize_t sendto(int fd, const void *buf, size_t n, int flags, const struct sockaddr *to,
               socklen_t tolen) {
    static ssize_t (*real)(int, const void *, size_t, int, const struct sockaddr *, socklen_t);
    if (!real) real = dlsym(RTLD_NEXT, "sendto");
    if (is_datagram(fd) && drop_one()) return (ssize_t)n;
    return real(fd, buf, n, flags, to, tolen);
}

ssize_t sendmsg(int fd, const struct msghdr *msg, int flags) {
    static ssize_t (*real)(int, const struct msghdr *, int);
    if (!real) real = dlsym(RTLD_NEXT, "sendmsg");
    if (is_datagram(fd) && drop_one()) {
        size_t n = 0;
        for (size_t i = 0; i < msg->msg_iovlen; i++) n += msg->msg_iov[i].iov_len;
        return (ssize_t)n;
    }
    return real(fd, msg, flags);
}

int sendmmsg(int fd, struct mmsghdr *v, unsigned int vlen, int flags) {
    static int (*real)(int, struct mmsghdr *, unsigned int, int);
    static ssize_t (*real_msg)(int, const struct msghdr *, int);
    if (!real) real = dlsym(RTLD_NEXT, "sendmmsg");
    if (!real_msg) real_msg = dlsym(RTLD_NEXT, "sendmsg");
    if (!is_datagram(fd)) return real(fd, v, vlen, flags);
    /* Send the kept ones one by one; a dropped one counts as sent. */
    for (unsigned int i = 0; i < vlen; i++) {
        size_t n = 0;
        for (size_t k = 0; k < v[i].msg_hdr.msg_iovlen; k++) n += v[i].msg_hdr.msg_iov[k].iov_len;
        if (drop_one()) {
            v[i].msg_len = (unsigned int)n;
            continue;
        }
        ssize_t r = real_msg(fd, &v[i].msg_hdr, flags);
        if (r < 0) return i == 0 ? -1 : (int)i;
        v[i].msg_len = (unsigned int)r;
    }
    return (int)vlen;
}

#!/usr/bin/env bash
# Make a DDS Security keystore for the hgq suite with the openssl CLI (no ROS, no
# `ros2 security`): one CA, one enclave (identity + permissions) per node, a signed
# governance document. The layout is sros2's, so ROS_SECURITY_KEYSTORE=DIR works for
# hgq's nodes (crates/hgq_node/src/security.rs) and rmw_fastrtps alike.
#
#   launch_scripts/make_keystore.sh [--namespace NS]... [--enclave NAME]... [--days N] DIR
#
#   --namespace NS   also make the suite's enclaves under NS (/auv1/block_planner, ...);
#                    repeatable. The root namespace is always made.
#   --enclave NAME   an extra enclave with the operator's permissions (goals, spawns,
#                    service and action calls), e.g. /my_tool; repeatable.
#   --days N         validity of the certificates and permissions (default 3650)
#
# DIR gets (files of one enclave shown once; every enclave has the same seven):
#
#   DIR/public/ca.cert.pem                 the CA (identity CA and permissions CA)
#   DIR/public/identity_ca.cert.pem        = ca.cert.pem
#   DIR/public/permissions_ca.cert.pem     = ca.cert.pem
#   DIR/private/ca.key.pem                 the CA's key (mode 600; nodes never read it)
#   DIR/enclaves/governance.xml, .p7s      the domain rules, signed by the CA
#   DIR/enclaves/<enclave>/identity_ca.cert.pem    = public/ca.cert.pem
#   DIR/enclaves/<enclave>/permissions_ca.cert.pem = public/ca.cert.pem
#   DIR/enclaves/<enclave>/governance.p7s          = enclaves/governance.p7s
#   DIR/enclaves/<enclave>/cert.pem        the enclave's identity, subject CN=<enclave>
#   DIR/enclaves/<enclave>/key.pem         its private key (unencrypted PKCS#8, mode 600:
#                                          RustDDS reads no encrypted identity key)
#   DIR/enclaves/<enclave>/permissions.xml, .p7s   what it may publish, signed by the CA
#
# Enclaves: /auv_sim /obstacle_sensor /block_planner /path_selector /hgq_record
# /hgq_monitor (a node's default enclave is its fully qualified name) and /operator
# (goals, spawned obstacles, a /map, service and action calls: tests, tools, rclpy).
#
# Governance: unauthenticated participants refused, join access control on, every
# RTPS message between participants encrypted and authenticated (rtps_protection_kind
# ENCRYPT: AES-GCM with per-participant keys from the authentication handshake),
# every topic read- and write-access controlled by the permissions; domains 0-232.
# Not sros2's default, which also protects each topic's data and metadata: RustDDS
# 0.15.1 fails there (a participant's writer cannot encode for its own reader,
# e.g. ros_discovery_info, and readers keep reporting "Could not find decode key
# materials" with six participants), so discovery, liveliness, metadata and data
# protection are NONE and the RTPS message protection carries the confidentiality.
#
# Permissions: every enclave may subscribe to every topic; it may publish only its own
# topics (the README's topic table) plus rosout, ros_discovery_info,
# parameter_events, /diagnostics and its own service replies. So only /block_planner
# may publish hgq/block_route and hgq/obstacles, only the operator goal_pose.
#
# All EC prime256v1 / ECDSA-SHA256, as RustDDS and Fast DDS both take. A DIR that
# already holds a keystore is refused (delete it first), so a keystore is never
# half-overwritten.
set -euo pipefail

die() { echo "make_keystore.sh: $*" >&2; exit 1; }
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }

namespaces=("")
extra=()
days=3650
dir=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --namespace)
            [[ $# -ge 2 ]] || die "--namespace needs a name"
            ns="$2"; shift 2
            [[ "$ns" =~ ^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$ ]] ||
                die "--namespace wants a ROS namespace like /auv1, got '$ns'"
            ns="${ns#/}"; namespaces+=("$ns") ;;
        --enclave)
            [[ $# -ge 2 ]] || die "--enclave needs a name"
            e="$2"; shift 2
            [[ "$e" =~ ^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$ ]] ||
                die "--enclave wants a name like /my_tool, got '$e'"
            extra+=("${e#/}") ;;
        --days)
            [[ $# -ge 2 && "$2" =~ ^[1-9][0-9]*$ ]] || die "--days needs a positive integer"
            days="$2"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        -*) usage >&2; die "unknown option: $1" ;;
        *) [[ -z "$dir" ]] || die "one DIR only"; dir="$1"; shift ;;
    esac
done
[[ -n "$dir" ]] || { usage >&2; die "no DIR given"; }
command -v openssl >/dev/null || die "the openssl command is needed (apt-get install openssl)"
[[ ! -e "$dir/enclaves" && ! -e "$dir/public" && ! -e "$dir/private" ]] ||
    die "$dir already holds a keystore; remove it first"

mkdir -p "$dir/public" "$dir/private" "$dir/enclaves"
dir="$(cd "$dir" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
umask 077

# ---- the CA ---------------------------------------------------------------------
openssl ecparam -name prime256v1 -out "$tmp/ec.pem"
openssl req -x509 -newkey "param:$tmp/ec.pem" -nodes -sha256 -days "$days" \
    -keyout "$dir/private/ca.key.pem" -out "$dir/public/ca.cert.pem" \
    -subj "/CN=hgq keystore CA" 2>/dev/null
chmod 644 "$dir/public/ca.cert.pem"
cp "$dir/public/ca.cert.pem" "$dir/public/identity_ca.cert.pem"
cp "$dir/public/ca.cert.pem" "$dir/public/permissions_ca.cert.pem"

sign() { # sign IN.xml OUT.p7s: S/MIME (multipart/signed, text), as sros2 and RustDDS read
    openssl smime -sign -text -in "$1" -out "$2" -signer "$dir/public/ca.cert.pem" \
        -inkey "$dir/private/ca.key.pem"
}

# ---- governance -------------------------------------------------------------------
cat >"$dir/enclaves/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_domain_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>0</min>
          <max>232</max>
        </id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>NONE</discovery_protection_kind>
      <liveliness_protection_kind>NONE</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>false</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$dir/enclaves/governance.xml" "$dir/enclaves/governance.p7s"

# ---- what each enclave may publish (DDS topic names: rt/ topics, rr/ replies) ------
# node_topics NODE PREFIX: PREFIX is "" or "ns/" (the namespace, no leading slash).
node_topics() {
    local n="$1" p="$2"
    printf '%s\n' rt/rosout ros_discovery_info rt/parameter_events rt/diagnostics "rr/$p$n/*"
    case "$n" in
        auv_sim) printf '%s\n' "rt/${p}auv/odom" "rt/${p}auv/ground_truth" rt/tf rt/clock \
            "rt/${p}sim/world_changes" ;;
        obstacle_sensor) printf '%s\n' "rt/${p}sonar/detections" "rt/${p}sim/obstacles" rt/tf_static ;;
        block_planner) printf '%s\n' "rt/${p}hgq/obstacles" "rt/${p}hgq/block_route" \
            "rt/${p}hgq/blocks" "rt/${p}hgq/goal" "rt/${p}hgq/odom_drift" "rt/${p}hgq/planner_journal" ;;
        path_selector) printf '%s\n' "rt/${p}auv/cmd_vel" "rt/${p}hgq/path" "rt/${p}hgq/candidates" \
            "rt/${p}hgq/q_field" "rt/${p}hgq/estimate" "rt/${p}hgq/goal" "rt/${p}hgq/odom_drift" \
            "rt/${p}hgq/held_obstacles" "rt/${p}hgq/selector_journal" rt/tf "rr/${p}hgq/get_plan*" "rt/${p}navigate_to_pose/_action/*" \
            "rr/${p}navigate_to_pose/_action/*" ;;
        hgq_record | hgq_monitor) ;;
        operator) printf '%s\n' rt/goal_pose "rt/*/goal_pose" rt/sim/spawn_obstacle \
            "rt/*/sim/spawn_obstacle" rt/map "rt/*/map" "rq/*" ;;
        *) die "no permissions known for $n" ;;
    esac
}

not_before="$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')"
not_after="$(date -u +%Y-%m-%dT%H:%M:%S -d "+$days days")"

enclave() { # enclave PATH NODE PREFIX  (PATH without leading slash, e.g. auv1/block_planner)
    local path="$1" node="$2" prefix="$3" e="$dir/enclaves/$1" cn="/$1"
    mkdir -p "$e"
    openssl req -newkey "param:$tmp/ec.pem" -nodes -sha256 -keyout "$e/key.pem" \
        -out "$tmp/req.pem" -subj "/CN=${cn//\//\\/}" 2>/dev/null
    openssl x509 -req -sha256 -days "$days" -in "$tmp/req.pem" -CA "$dir/public/ca.cert.pem" \
        -CAkey "$dir/private/ca.key.pem" -set_serial "0x$(openssl rand -hex 8)" \
        -out "$e/cert.pem" 2>/dev/null
    cp "$dir/public/ca.cert.pem" "$e/identity_ca.cert.pem"
    cp "$dir/public/ca.cert.pem" "$e/permissions_ca.cert.pem"
    cp "$dir/enclaves/governance.p7s" "$e/governance.p7s"
    {
        cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$cn">
      <subject_name>CN=$cn</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range>
            <min>0</min>
            <max>232</max>
          </id_range>
        </domains>
        <publish>
          <topics>
EOF
        node_topics "$node" "$prefix" | sed 's|.*|            <topic>&</topic>|'
        cat <<EOF
          </topics>
        </publish>
        <subscribe>
          <topics>
            <topic>*</topic>
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
    } >"$e/permissions.xml"
    sign "$e/permissions.xml" "$e/permissions.p7s"
    chmod 644 "$e"/*.pem "$e"/*.xml "$e"/*.p7s
    chmod 600 "$e/key.pem"
}

nodes=(auv_sim obstacle_sensor block_planner path_selector hgq_record hgq_monitor)
for ns in "${namespaces[@]}"; do
    prefix="${ns:+$ns/}"
    for n in "${nodes[@]}"; do enclave "$prefix$n" "$n" "$prefix"; done
done
enclave operator operator ""
for e in "${extra[@]}"; do enclave "$e" operator ""; done
chmod 644 "$dir/enclaves/governance.xml" "$dir/enclaves/governance.p7s" "$dir/public"/*.pem
chmod 700 "$dir/private"
echo "keystore in $dir: $(find "$dir/enclaves" -name cert.pem | wc -l) enclaves"

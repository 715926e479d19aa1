//! `hgq bench` restricted to generated 2D maps (the same measuring code, `bench::run`,
//! without the 3D maps and the convergence series), for before / after comparisons of
//! the switch: `target/release/examples/bench_2d [SIDES...]` (default 50 100 200),
//! prints the bench's tables (the switch table, the growth exponents over the given
//! sides and the targets).
use hgq_cli::bench::{print_tables, run, BenchOpts};

fn main() {
    let sides: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let opts = BenchOpts {
        sizes_2d: if sides.is_empty() {
            vec![50, 100, 200]
        } else {
            sides
        },
        sizes_3d: vec![],
        conv_sizes: vec![],
        conv_seeds: 1,
        ..BenchOpts::full()
    };
    let r = run(&opts, &mut |_, _, _| {});
    print!("{}", print_tables(&r));
}

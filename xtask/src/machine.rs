//! `cargo xtask bench machine`: how close the fluid step comes to this machine.
//!
//! Measures the machine's two ceilings, then places each pass of the dam break
//! (20,000 fluid particles, Wendland C2 at h = √2 dx) under them (Williams, Waterman &
//! Patterson 2009, the roofline model):
//! - memory bandwidth: a STREAM triad a = b + s c over three 256 MB arrays (McCalpin
//!   1995), counted as STREAM counts it (24 bytes an element, no write-allocate);
//! - peak floating-point rate: independent chains of multiply-adds, as the project
//!   builds (baseline x86-64: SSE2, no FMA) and, where the CPU has them, with AVX2 and
//!   FMA enabled at run time (what a SIMD lever could reach).
//!
//! Bytes and flops per pair of each pass are counted from the code (documented at
//! [`PASSES`]), not measured by counters: the fractions are estimates, good to a factor
//! well under 2, which is what choosing a lever needs.

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use serde_json::json;

/// Best of `repeats` wall times of `f`, s.
fn best_of(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// STREAM triad bandwidth on `threads` threads, bytes/s.
fn triad(threads: usize) -> f64 {
    const N: usize = 1 << 25;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
    pool.install(|| {
        use rayon::prelude::*;
        let b = vec![1.0f64; N];
        let c = vec![2.0f64; N];
        let mut a = vec![0.0f64; N];
        let s = black_box(3.0);
        let seconds = best_of(5, || {
            a.par_chunks_mut(1 << 16).zip(b.par_chunks(1 << 16)).zip(c.par_chunks(1 << 16)).for_each(|((a, b), c)| {
                for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
                    *a = b + s * c;
                }
            });
            black_box(&a);
        });
        24.0 * N as f64 / seconds
    })
}

/// Chains of `x = x a + b` over 32 independent accumulators, as the default build
/// compiles them (a multiply and an add: 2 flops).
fn chains_portable(rounds: usize) -> f64 {
    let (a, b) = (black_box(0.999_999), black_box(1e-7));
    let mut acc = [1.0f64; 32];
    for _ in 0..rounds {
        for x in &mut acc {
            *x = *x * a + b;
        }
    }
    black_box(acc).iter().sum()
}

/// The same chains with fused multiply-adds on 4-wide AVX2 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn chains_fma(rounds: usize) -> f64 {
    let (a, b) = (black_box(0.999_999), black_box(1e-7));
    let mut acc = [1.0f64; 32];
    for _ in 0..rounds {
        for x in &mut acc {
            *x = x.mul_add(a, b);
        }
    }
    black_box(acc).iter().sum()
}

fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Peak flop rate of `threads` threads running `chains`, flop/s.
fn peak(threads: usize, fma: bool) -> f64 {
    const ROUNDS: usize = 20_000_000;
    let seconds = best_of(3, || {
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| {
                    #[cfg(target_arch = "x86_64")]
                    if fma {
                        // SAFETY: only called where the CPU reports AVX2 and FMA.
                        return black_box(unsafe { chains_fma(ROUNDS) });
                    }
                    black_box(chains_portable(ROUNDS))
                });
            }
        });
    });
    (threads * ROUNDS * 32 * 2) as f64 / seconds
}

/// One pass of the fluid step as the roofline sees it: the stage it is timed under and
/// what each neighbour-list entry costs.
struct Pass {
    stage: &'static str,
    /// Bytes each list entry streams from memory: the 4-byte neighbour index, the 8-byte
    /// (∂W/∂r)/r (written by the geometry, with its write-allocate read, then read by
    /// each pass). The neighbour's own fields (position, velocity, pressure term) are
    /// not counted: the lattice order keeps neighbours close, so they come from cache.
    bytes: f64,
    /// Floating-point operations per entry (a square root counts one): the nearest-image
    /// r_ij and |r_ij|² (5) in every pass, then the pass's own arithmetic.
    flops: f64,
    what: &'static str,
}

const PASSES: [Pass; 2] = [
    Pass {
        stage: "density",
        bytes: (4.0 + 16.0) + 12.0,
        flops: (5.0 + 9.0) + (5.0 + 8.0),
        what: "the pair geometry the continuity equation and the forces share (√, q = r/h, Wendland C2 (∂W/∂r)/r, \
               stored), then continuity: (v_i − v_j)·r_ij (∂W/∂r)/r, summed",
    },
    Pass {
        stage: "forces",
        bytes: 12.0,
        flops: 5.0 + 26.0,
        what: "pressure (p_i/n_i² + p_j/n_j²) ∇W, Morris viscosity (one division), the nearest pair, four sums",
    },
];

/// `cargo xtask bench machine`: the ceilings, and each pass of the dam break under them.
pub fn machine(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads: Vec<usize> = if cores >= 2 { vec![1, 2] } else { vec![1] };
    let fma = has_fma();
    let mut ceilings = Vec::new();
    for &t in &threads {
        let (bandwidth, portable) = (triad(t), peak(t, false));
        let vector = if fma { Some(peak(t, true)) } else { None };
        println!(
            "{t} thread(s): triad {:.2} GB/s, portable peak {:.2} Gflop/s, AVX2+FMA peak {}",
            bandwidth / 1e9,
            portable / 1e9,
            vector.map_or("n/a".into(), |v| format!("{:.2} Gflop/s", v / 1e9))
        );
        ceilings.push((t, bandwidth, portable, vector));
    }
    let mut text = format!(
        "# How close to the machine\n\n`cargo xtask bench machine` on {}.\n\n\
         | threads | STREAM triad GB/s | peak Gflop/s, as built (SSE2, mul + add) | peak Gflop/s, AVX2 + FMA |\n|---|---|---|---|\n",
        crate::bench::machine()
    );
    for (t, bandwidth, portable, vector) in &ceilings {
        writeln!(
            text,
            "| {t} | {:.2} | {:.2} | {} |",
            bandwidth / 1e9,
            portable / 1e9,
            vector.map_or("n/a".into(), |v| format!("{:.2}", v / 1e9))
        )?;
    }
    let mut passes = Vec::new();
    text.push_str(
        "\nEach pass of the dam break at a/dx = 100 (20,000 fluid particles, Wendland C2 at h = √2 dx), \
         300 steps, against the ceilings of the same thread count. List entries are the pairs within the support \
         times (1 + skin)^2 = 1.21 (skin 0.1, 2D). Bytes and flops per entry are counted from the code \
         (`xtask/src/machine.rs`).\n\n\
         | threads | pass | s | list entries/s | B/entry | flop/entry | GB/s | Gflop/s | roofline Gflop/s (as built) | fraction | bound by |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (t, bandwidth, portable, _) in &ceilings {
        let run = crate::bench::dam_break_run(*t, 300)?;
        let entries = run["pair_interactions"].as_f64().unwrap_or(0.0) * 1.21;
        let stages = run["stages"].as_array().cloned().unwrap_or_default();
        for pass in &PASSES {
            let seconds = stages
                .iter()
                .find(|s| s[0].as_str() == Some(pass.stage))
                .and_then(|s| s[1].as_f64())
                .unwrap_or(f64::NAN);
            let rate = entries / seconds;
            let (gbs, gflops) = (rate * pass.bytes / 1e9, rate * pass.flops / 1e9);
            let intensity = pass.flops / pass.bytes;
            let roof = (intensity * bandwidth).min(*portable) / 1e9;
            let bound = if intensity * bandwidth < *portable { "memory" } else { "compute" };
            writeln!(
                text,
                "| {t} | {} | {seconds:.3} | {rate:.3e} | {:.0} | {:.0} | {gbs:.2} | {gflops:.2} | {roof:.2} | {:.0} % | {bound} |",
                pass.stage,
                pass.bytes,
                pass.flops,
                100.0 * gflops / roof
            )?;
            passes.push(json!({"threads": t, "stage": pass.stage, "seconds": seconds, "entries_per_second": rate,
                "bytes_per_entry": pass.bytes, "flops_per_entry": pass.flops, "gb_per_second": gbs,
                "gflops": gflops, "roofline_gflops": roof, "what": pass.what}));
        }
    }
    text.push_str("\nWhat each pass does per entry:\n\n");
    for pass in &PASSES {
        writeln!(text, "- {}: {}", pass.stage, pass.what)?;
    }
    let ceilings: Vec<_> = ceilings
        .iter()
        .map(|(t, b, p, v)| json!({"threads": t, "triad_bytes_per_second": b, "peak_flops_portable": p, "peak_flops_avx2_fma": v}))
        .collect();
    std::fs::write(dir.join("machine.md"), &text)?;
    std::fs::write(
        dir.join("machine.json"),
        serde_json::to_string_pretty(
            &json!({"machine": crate::bench::machine(), "ceilings": ceilings, "passes": passes}),
        )? + "\n",
    )?;
    println!("{text}\nwritten {}", dir.join("machine.md").display());
    Ok(())
}

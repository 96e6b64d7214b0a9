//! Micro-benchmarks (divan): the kernel evaluations every pair pays, and the neighbour
//! search that finds the pairs. `cargo bench -p sph-physics`; `cargo xtask bench`
//! includes the table in its report.

use divan::Bencher;
use sph_core::{KernelChoice, Real, Space, Vector};
use sph_neighbours::{CellList, NeighbourLists};
use sph_physics::Kernel;
use sph_physics::geometry::{PairGeometry, Pairs};

fn main() {
    divan::main();
}

const KERNELS: [KernelChoice; 3] = [KernelChoice::CubicSpline, KernelChoice::QuinticSpline, KernelChoice::WendlandC2];

/// 4096 distances spread over the support.
fn distances(kernel: &Kernel<2>) -> Vec<Real> {
    (0..4096).map(|k| kernel.support_radius() * (k as Real + 0.5) / 4096.0).collect()
}

/// W(r) over 4096 distances.
#[divan::bench(args = KERNELS)]
fn kernel_value(bencher: Bencher, choice: KernelChoice) {
    let kernel = Kernel::<2>::new(choice, 0.01);
    let r = distances(&kernel);
    bencher
        .counter(divan::counter::ItemsCount::new(r.len()))
        .bench(|| r.iter().map(|&r| kernel.value(divan::black_box(r))).sum::<Real>());
}

/// (∂W/∂r)/r over 4096 distances.
#[divan::bench(args = KERNELS)]
fn kernel_derivative_over_r(bencher: Bencher, choice: KernelChoice) {
    let kernel = Kernel::<2>::new(choice, 0.01);
    let r = distances(&kernel);
    bencher
        .counter(divan::counter::ItemsCount::new(r.len()))
        .bench(|| r.iter().map(|&r| kernel.derivative_over_r(divan::black_box(r))).sum::<Real>());
}

/// A jittered square lattice of `side`² particles at spacing 1/side.
fn lattice(side: usize) -> Vec<Vector<2>> {
    let mut rng = 12345u64;
    let mut jitter = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((rng >> 11) as Real / (1u64 << 53) as Real - 0.5) * 0.2
    };
    let dx = 1.0 / side as Real;
    (0..side * side)
        .map(|k| {
            Vector::<2>::new(((k % side) as Real + 0.5 + jitter()) * dx, ((k / side) as Real + 0.5 + jitter()) * dx)
        })
        .collect()
}

/// Cell binning, index-sorted lists and a count of the pairs within the support of 10k and 40k particles,
/// Wendland C2 at h = √2 dx (about 25 neighbours, the dam-break benchmark's setting).
#[divan::bench(args = [100, 200])]
fn neighbour_search(bencher: Bencher, side: usize) {
    let positions = lattice(side);
    let kernel = Kernel::<2>::new(KernelChoice::WendlandC2, std::f64::consts::SQRT_2 / side as Real);
    let radius = kernel.support_radius();
    let (mut cells, mut lists) = (CellList::default(), NeighbourLists::default());
    let space = Space::open();
    bencher.counter(divan::counter::ItemsCount::new(positions.len())).bench_local(|| {
        cells.rebuild_in(&positions, radius, space);
        lists.build_sorted(&cells, &positions, 0..positions.len(), radius);
        Pairs::new(&positions, &lists, &kernel, &space, &PairGeometry::default()).count()
    });
}

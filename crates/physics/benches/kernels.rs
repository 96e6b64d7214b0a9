//! Micro-benchmarks (divan): the kernel evaluations every pair pays, the neighbour
//! search that finds the pairs, and issue 18's two traversal levers measured alone: a
//! density sweep by lists against one over cell-sorted particles, and a pressure-force
//! sweep with each pair evaluated twice against once. `cargo bench -p sph-physics`; `cargo xtask bench`
//! includes the table in its report.

use divan::Bencher;
use sph_core::{KernelChoice, Real, Space, Vector};
use sph_neighbours::{CellList, NeighbourLists};
use sph_physics::Kernel;
use sph_physics::geometry::{BATCH, PairGeometry, Pairs, for_each_batch_within};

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

/// How a summation-density sweep (Σ_j W_ij over the support, the simplest pair loop)
/// finds its pairs: issue 18's lever of traversing cells over cell-sorted particles
/// instead of reading stored Verlet lists, measured on its own (one thread).
#[derive(Clone, Copy, Debug)]
enum Traversal {
    /// The project's way: index-sorted Verlet lists with the 10 % skin, read in batches
    /// of 32 ([`Pairs::for_each_batch`]).
    Lists,
    /// No lists: particles sorted by cell, each particle's candidates the contiguous
    /// runs (one per stencil row) of its (2k + 1)² stencil of cells of edge support / k,
    /// filtered in the same batches without an index per candidate. Without a skin: the
    /// sort is cheap enough to redo at every step (`cell_sort`).
    CellsOfSupportOver1,
    CellsOfSupportOver2,
    CellsOfSupportOver3,
}

/// Particles sorted into square cells of edge at least `edge` over the unit square: their
/// positions in cell order, each one's index before the sort, and where each cell starts
/// (row-major cells, so a stencil row of cells is one contiguous run).
struct CellSorted {
    positions: Vec<Vector<2>>,
    index: Vec<usize>,
    start: Vec<usize>,
    side: usize,
}

impl CellSorted {
    fn new(positions: &[Vector<2>], edge: Real) -> Self {
        let side = (1.0 / edge).floor().max(1.0) as usize;
        let cell = |x: &Vector<2>| {
            let c = |v: Real| ((v * side as Real) as usize).min(side - 1);
            c(x[1]) * side + c(x[0])
        };
        let mut start = vec![0usize; side * side + 1];
        positions.iter().for_each(|x| start[cell(x) + 1] += 1);
        (0..side * side).for_each(|c| start[c + 1] += start[c]);
        let mut fill = start.clone();
        let (mut sorted, mut index) = (vec![Vector::<2>::zeros(); positions.len()], vec![0; positions.len()]);
        for (i, x) in positions.iter().enumerate() {
            let c = cell(x);
            (sorted[fill[c]], index[fill[c]]) = (*x, i);
            fill[c] += 1;
        }
        CellSorted { positions: sorted, index, start, side }
    }

    /// Σ W over the support of every particle, in cell order, into `out`; the cells'
    /// edge is at least the support over `reach`.
    fn density(&self, kernel: &Kernel<2>, reach: usize, out: &mut [Real]) {
        let support2 = kernel.support_radius().powi(2);
        let (mut squared, mut values) = ([0.0; BATCH], [0.0; BATCH]);
        for cy in 0..self.side {
            let rows = cy.saturating_sub(reach)..=(cy + reach).min(self.side - 1);
            for cx in 0..self.side {
                let (x0, x1) = (cx.saturating_sub(reach), (cx + reach).min(self.side - 1));
                let c = cy * self.side + cx;
                let members = self.start[c]..self.start[c + 1];
                for (x_i, density) in self.positions[members.clone()].iter().zip(&mut out[members]) {
                    let mut sum = 0.0;
                    for row in rows.clone() {
                        let run =
                            &self.positions[self.start[row * self.side + x0]..self.start[row * self.side + x1 + 1]];
                        for batch in run.chunks(BATCH) {
                            let mut within = 0;
                            for x_j in batch {
                                let r2 = (x_i - x_j).norm_squared();
                                squared[within] = r2;
                                within += usize::from(r2 < support2);
                            }
                            kernel.values_of_squared(&squared[..within], &mut values[..within]);
                            sum += values[..within].iter().sum::<Real>();
                        }
                    }
                    *density = sum;
                }
            }
        }
    }
}

/// The sweeps' scene: a jittered lattice of 141² (the 20k dam-break column's count),
/// Wendland C2 at h = √2 dx (25 pairs a particle), and its index-sorted Verlet lists with
/// the project's 10 % skin.
struct Column {
    positions: Vec<Vector<2>>,
    kernel: Kernel<2>,
    lists: NeighbourLists,
}

impl Column {
    fn new() -> Self {
        let side = 141;
        let positions = lattice(side);
        let kernel = Kernel::<2>::new(KernelChoice::WendlandC2, std::f64::consts::SQRT_2 / side as Real);
        let radius = kernel.support_radius() * 1.1;
        let (mut cells, mut lists) = (CellList::default(), NeighbourLists::default());
        cells.rebuild_in(&positions, radius, Space::open());
        lists.build_sorted(&cells, &positions, 0..positions.len(), radius);
        Column { positions, kernel, lists }
    }
}

/// Σ_j W_ij at the 20k dam-break column's density (a jittered lattice of 141² at h = √2 dx,
/// Wendland C2), one sweep over every particle, by lists or by cells; the sweeps'
/// results agree to rounding (checked before timing). The sort by cell is timed apart
/// (`cell_sort`): it is what each list rebuild would pay instead of the lists.
#[divan::bench(args = [
    Traversal::Lists,
    Traversal::CellsOfSupportOver1,
    Traversal::CellsOfSupportOver2,
    Traversal::CellsOfSupportOver3,
])]
fn density_sweep(bencher: Bencher, traversal: Traversal) {
    let Column { positions, kernel, lists } = Column::new();
    let space = Space::open();
    let geometry = PairGeometry::default();
    let pairs = Pairs::new(&positions, &lists, &kernel, &space, &geometry);
    let by_lists = |out: &mut [Real]| {
        let mut values = [0.0; BATCH];
        for (i, density) in out.iter_mut().enumerate() {
            let mut sum = 0.0;
            pairs.for_each_batch(i, |near| {
                let values = &mut values[..near.len()];
                kernel.values_of_squared(near.squared, values);
                sum += values.iter().sum::<Real>();
            });
            *density = sum;
        }
    };
    let reach = match traversal {
        Traversal::Lists | Traversal::CellsOfSupportOver1 => 1,
        Traversal::CellsOfSupportOver2 => 2,
        Traversal::CellsOfSupportOver3 => 3,
    };
    let sorted = CellSorted::new(&positions, kernel.support_radius() / reach as Real);
    let (mut listed, mut celled) = (vec![0.0; positions.len()], vec![0.0; positions.len()]);
    by_lists(&mut listed);
    sorted.density(&kernel, reach, &mut celled);
    let worst =
        (celled.iter().zip(&sorted.index)).map(|(c, &i)| ((c - listed[i]) / listed[i]).abs()).fold(0.0, Real::max);
    assert!(worst < 1e-12, "the two sweeps disagree by {worst:e}");
    let mut out = vec![0.0; positions.len()];
    bencher.counter(divan::counter::ItemsCount::new(positions.len())).bench_local(|| match traversal {
        Traversal::Lists => by_lists(&mut out),
        _ => sorted.density(&kernel, reach, &mut out),
    });
}

/// The sort by cell (edge half the support) [`density_sweep`]'s cells traversal needs at
/// each step (one thread).
#[divan::bench]
fn cell_sort(bencher: Bencher) {
    let Column { positions, kernel, .. } = Column::new();
    let edge = kernel.support_radius() / 2.0;
    bencher.counter(divan::counter::ItemsCount::new(positions.len())).bench_local(|| CellSorted::new(&positions, edge));
}

/// How a pressure-force sweep (a_i = −Σ_j (p_i/n_i² + p_j/n_j²) ∇W_ij, the shape of the
/// interaction pass's main term, alone or with a Morris-like viscosity and a conduction
/// heat, the rest of a thermal fluid's pair) uses its pairs: issue 18's lever of
/// evaluating each pair once, measured on its own (one thread).
#[derive(Clone, Copy, Debug)]
enum PairUse {
    /// The project's way: every particle gathers over its whole list, so each pair is
    /// evaluated twice, once from each side, and each sum is one particle's own.
    Gather,
    /// Each pair once, from the lower index (the entries j > i of each list), its force
    /// added to i and subtracted from j: half the evaluations, a scattered write each.
    /// Bitwise equal across thread counts only with a fixed-order reduction of the
    /// scattered parts, not built here.
    HalfScatter,
    /// The same two with viscosity and heat in each pair.
    GatherThermalFluid,
    HalfScatterThermalFluid,
    /// Each pair once with a reduction whose order does not depend on the thread count
    /// (what the determinism contract needs): fixed blocks of particles, each block's
    /// pairs in index order into the block's own sums, the parts bound for a later block
    /// queued by destination; then each block adds the queues addressed to it in block
    /// order. Timed on one thread, checked bitwise equal on 1 and 2 threads before timing.
    HalfBlockedThermalFluid,
}

/// One particle's sums (zero by default).
#[derive(Clone, Copy, Default)]
struct Rates {
    force: Vector<2>,
    heat: Real,
}

/// See [`PairUse`]: the rates of a 141² jittered lattice (Wendland C2 at h = √2 dx,
/// Verlet lists with the 10 % skin) with smooth pressure, number density, velocity and
/// temperature fields; each pair-once sweep agrees with its gather to rounding (checked
/// before timing).
#[divan::bench(args = [
    PairUse::Gather,
    PairUse::HalfScatter,
    PairUse::GatherThermalFluid,
    PairUse::HalfScatterThermalFluid,
    PairUse::HalfBlockedThermalFluid,
])]
fn pressure_sweep(bencher: Bencher, pair_use: PairUse) {
    let Column { positions, kernel, lists } = Column::new();
    let n = positions.len();
    let field = |f: fn(&Vector<2>) -> Real| positions.iter().map(f).collect::<Vec<Real>>();
    let p_over_n2 = field(|x| (1.0 + x[0] + 0.5 * x[1]) / (1.0 + 0.1 * x[1]));
    let number_density = field(|x| 1.0 + 0.1 * x[1]);
    let temperature = field(|x| 40.0 + 40.0 * x[0] * x[0]);
    let velocity: Vec<Vector<2>> = positions.iter().map(|x| Vector::<2>::new(x[1] * x[1], -x[0] * x[1])).collect();
    let (half, thermal) = match pair_use {
        PairUse::Gather => (false, false),
        PairUse::HalfScatter => (true, false),
        PairUse::GatherThermalFluid => (false, true),
        PairUse::HalfScatterThermalFluid | PairUse::HalfBlockedThermalFluid => (true, true),
    };
    let inputs = ThermalPairs {
        positions: &positions,
        lists: &lists,
        kernel: &kernel,
        p_over_n2: &p_over_n2,
        number_density: &number_density,
        temperature: &temperature,
        velocity: &velocity,
        support2: kernel.support_radius().powi(2),
        eta2: 0.01 * kernel.smoothing_length * kernel.smoothing_length,
        thermal,
    };
    let on = |threads: usize, half: bool, blocked: bool| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut rates = vec![Rates::default(); n];
        pool.install(|| if blocked { inputs.blocked(&mut rates) } else { inputs.sweep(half, &mut rates) });
        rates
    };
    let blocked = matches!(pair_use, PairUse::HalfBlockedThermalFluid);
    let (gathered, tried) = (on(1, false, false), on(1, half, blocked));
    let largest = |v: fn(&Rates) -> Real| gathered.iter().map(v).fold(0.0, Real::max);
    let (force_scale, heat_scale) = (largest(|r| r.force.norm()), largest(|r| r.heat.abs()).max(Real::MIN_POSITIVE));
    for (a, b) in gathered.iter().zip(&tried) {
        assert!((a.force - b.force).norm() < 1e-12 * force_scale, "forces disagree");
        assert!((a.heat - b.heat).abs() < 1e-12 * heat_scale, "heat disagrees");
    }
    if blocked {
        let two = on(2, half, blocked);
        assert!(tried.iter().zip(&two).all(|(a, b)| a.force == b.force && a.heat.to_bits() == b.heat.to_bits()));
    }
    // Timed on one thread (the blocked reduction's rayon calls run on a pool of one).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut out = vec![Rates::default(); n];
    bencher
        .counter(divan::counter::ItemsCount::new(n))
        .bench_local(|| pool.install(|| if blocked { inputs.blocked(&mut out) } else { inputs.sweep(half, &mut out) }));
}

/// What [`pressure_sweep`] reads.
struct ThermalPairs<'a> {
    positions: &'a [Vector<2>],
    lists: &'a NeighbourLists,
    kernel: &'a Kernel<2>,
    p_over_n2: &'a [Real],
    number_density: &'a [Real],
    temperature: &'a [Real],
    velocity: &'a [Vector<2>],
    support2: Real,
    eta2: Real,
    /// With viscosity and heat, or the pressure force alone.
    thermal: bool,
}

/// A block's parts for each later block (`[k]`: block b + 1 + k), by particle.
type LaterParts = Vec<Vec<(u32, Rates)>>;

/// Queues `part` for particle `j` of the later block `slot` (kept out of the pair loop,
/// whose every iteration it would otherwise weigh on).
#[cold]
#[inline(never)]
fn queue(later: &mut LaterParts, slot: usize, j: usize, part: Rates) {
    if later.len() <= slot {
        later.resize_with(slot + 1, Vec::new);
    }
    later[slot].push((j as u32, part));
}

/// Particles a block of [`ThermalPairs::blocked`] holds (fixed: the order of every sum
/// follows from it, never from the thread count).
const PAIR_BLOCK: usize = 2048;

impl ThermalPairs<'_> {
    /// The pair's force on i and heat into i (j's are their negatives).
    #[inline(always)]
    fn pair<const THERMAL: bool>(
        &self,
        i: usize,
        j: usize,
        r: Vector<2>,
        r2: Real,
        gradient: Real,
    ) -> (Vector<2>, Real) {
        let pressure = r * (-(self.p_over_n2[i] + self.p_over_n2[j]) * gradient);
        if !THERMAL {
            return (pressure, 0.0);
        }
        let weight = gradient * r2 / ((r2 + self.eta2) * self.number_density[i] * self.number_density[j]);
        let viscous = (self.velocity[i] - self.velocity[j]) * (1e-3 * weight);
        (pressure + viscous, 0.6 * (self.temperature[i] - self.temperature[j]) * weight)
    }

    /// Every particle's rates in index order on this thread: gathered over whole rows
    /// (`half` false), or over half rows with each pair's negatives scattered to j.
    fn sweep(&self, half: bool, out: &mut [Rates]) {
        if self.thermal { self.sweep_with::<true>(half, out) } else { self.sweep_with::<false>(half, out) }
    }

    fn sweep_with<const THERMAL: bool>(&self, half: bool, out: &mut [Rates]) {
        out.iter_mut().for_each(|r| *r = Rates::default());
        for i in 0..self.positions.len() {
            let row = self.lists.of(i);
            // The lists are ascending: a half row is the tail after i.
            let row = if half { &row[row.partition_point(|&j| j as usize <= i)..] } else { row };
            let mut sum = Rates::default();
            self.for_each_pair::<THERMAL>(i, row, |j, f, q| {
                sum.force += f;
                sum.heat += q;
                if half {
                    out[j].force -= f;
                    out[j].heat -= q;
                }
            });
            out[i].force += sum.force;
            out[i].heat += sum.heat;
        }
    }

    /// `each(j, force, heat)` for the entries of `row` within the support (i itself
    /// excluded), in row order, filtered in the project's batches
    /// ([`for_each_batch_within`]) and weighed a batch at a time.
    #[inline(always)]
    fn for_each_pair<const THERMAL: bool>(&self, i: usize, row: &[u32], mut each: impl FnMut(usize, Vector<2>, Real)) {
        let mut gradient = [0.0; BATCH];
        let space = Space::open();
        for_each_batch_within(&self.positions[i], row, self.positions, &space, self.support2, |near| {
            let gradient = &mut gradient[..near.len()];
            self.kernel.derivatives_over_r_of_squared(near.squared, gradient);
            for (k, &g) in gradient.iter().enumerate() {
                let j = near.index[k] as usize;
                if j != i {
                    let (f, q) = self.pair::<THERMAL>(i, j, near.offset[k], near.squared[k], g);
                    each(j, f, q);
                }
            }
        });
    }

    /// One block's half rows: its own sums into `own` (zeroed here), and the parts for
    /// later blocks by destination.
    fn block<const THERMAL: bool>(&self, b: usize, own: &mut [Rates]) -> LaterParts {
        let (first, end) = (b * PAIR_BLOCK, b * PAIR_BLOCK + own.len());
        own.iter_mut().for_each(|r| *r = Rates::default());
        let mut later = LaterParts::new();
        for i in first..end {
            let row = self.lists.of(i);
            let row = &row[row.partition_point(|&j| j as usize <= i)..];
            // i's own sum in registers, added once at the end of its row.
            let mut sum = Rates::default();
            self.for_each_pair::<THERMAL>(i, row, |j, f, q| {
                sum.force += f;
                sum.heat += q;
                if j < end {
                    own[j - first].force -= f;
                    own[j - first].heat -= q;
                } else {
                    queue(&mut later, j / PAIR_BLOCK - b - 1, j, Rates { force: -f, heat: -q });
                }
            });
            own[i - first].force += sum.force;
            own[i - first].heat += sum.heat;
        }
        later
    }

    fn block_any(&self, b: usize, own: &mut [Rates]) -> LaterParts {
        if self.thermal { self.block::<true>(b, own) } else { self.block::<false>(b, own) }
    }

    /// Every particle's rates, each pair evaluated once, bitwise the same on any thread
    /// count, into `out`.
    fn blocked(&self, out: &mut [Rates]) {
        use rayon::prelude::*;
        let later: Vec<LaterParts> =
            out.par_chunks_mut(PAIR_BLOCK).enumerate().map(|(b, own)| self.block_any(b, own)).collect();
        out.par_chunks_mut(PAIR_BLOCK).enumerate().for_each(|(c, own)| {
            for (b, parts) in later.iter().enumerate().take(c) {
                for &(j, part) in parts.get(c - b - 1).map_or(&[][..], |v| v.as_slice()) {
                    let slot = &mut own[j as usize - c * PAIR_BLOCK];
                    slot.force += part.force;
                    slot.heat += part.heat;
                }
            }
        });
    }
}

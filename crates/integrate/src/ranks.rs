//! A static scene spread over several ranks (`mpirun -n N sph-cli run CASE`).
//!
//! Every rank builds the same scene and the same conduction operator (stored or
//! computed), then sums only the rows of the particles it owns: slabs of the cell grid along the scene's longest
//! axis, cut so that each rank holds about the same number of material particles. Each
//! step a rank computes its rows, advances its particles, and sends the new
//! temperatures its neighbours' rows read (the halo: the particles within one support
//! radius of a slab border, and the images of the wall ghosts those rows read). Each
//! rate is the same row summed in the same order as on one process, so a run is
//! bitwise equal to the single-process run on any rank and thread count. What needs
//! every particle, a diagnostics record, a frame, a stability stop, gathers the owned
//! temperatures onto every rank first; a sum over particles (the heat through the
//! walls) is exact ([`ExactSum`]), so each rank's partial sum combines to the bits of
//! one process's whole sum.

use std::sync::Arc;

use sph_core::{Communicator, ExactSum, Particles, Real, slab_owners};
use sph_physics::conduction::operator::StaticConduction;
use sph_setup::Scene;

/// This rank's share of a static scene and the plan of its exchanges.
pub(crate) struct StaticShare {
    pub comm: Arc<dyn Communicator>,
    /// Material particles this rank owns, ascending.
    pub owned: Vec<usize>,
    /// Pairs of the whole operator, over every rank.
    pub total_pairs: usize,
    /// q and its part from the walls of each owned particle, W (2D: W/m).
    pub heat_rate: Vec<Real>,
    pub wall_rate: Vec<Real>,
    /// For each rank, the owned particles whose temperatures it reads, ascending.
    send: Vec<Vec<usize>>,
    /// For each rank, its particles that this rank reads, ascending (that rank's
    /// `send` list for this one).
    receive: Vec<Vec<usize>>,
    send_buffers: Vec<Vec<Real>>,
    receive_buffers: Vec<Vec<Real>>,
    /// The wall ghosts (0-based among the ghosts) this rank's rows read, ascending.
    pub ghosts: Vec<usize>,
    /// Every rank's owned particles, concatenated in rank order: where a gather lands.
    gathered_order: Vec<usize>,
    owned_counts: Vec<usize>,
    gathered: Vec<Real>,
}

impl StaticShare {
    /// Cuts the scene into slabs and plans this rank's exchanges, from the full
    /// operator (rows `0..material_count`, every rank holds the same one; each then keeps
    /// its own rows, [`StaticConduction::keep_rows`]).
    pub fn new<const D: usize>(
        comm: Arc<dyn Communicator>,
        scene: &Scene<D>,
        particles: &Particles<D>,
        conduction: &StaticConduction<D>,
    ) -> Self {
        let positions = &particles.position;
        let (mc, size, me) = (scene.material_count, comm.size(), comm.rank());
        // Layers one spacing thick: the cut can fall between any two lattice planes (slabs
        // a support thick left the cube at 40³ with 5 of 9 on one rank, 25 % more work).
        let owner = slab_owners(&positions[..mc], scene.spacing, size);
        let mut owned_by: Vec<Vec<usize>> = vec![Vec::new(); size];
        for (i, &r) in owner.iter().enumerate() {
            owned_by[r].push(i);
        }
        // What each rank reads of the others: its rows' material columns, and the images
        // of its rows' ghost columns (it computes those ghosts itself).
        let mut reads: Vec<Vec<usize>> = vec![Vec::new(); size];
        let mut ghosts = Vec::new();
        for i in 0..mc {
            let r = owner[i];
            conduction.for_each_column(particles, i, |j| {
                let read = if j < mc { Some(j) } else { scene.walls.image[j - mc] };
                if j >= mc && r == me {
                    ghosts.push(j - mc);
                }
                if let Some(k) = read.filter(|&k| owner[k] != r) {
                    reads[r].push(k);
                }
            });
        }
        for list in reads.iter_mut().chain([&mut ghosts]) {
            list.sort_unstable();
            list.dedup();
        }
        let send: Vec<Vec<usize>> =
            (0..size).map(|r| if r == me { Vec::new() } else { filter_owned(&reads[r], &owner, me) }).collect();
        let receive: Vec<Vec<usize>> =
            (0..size).map(|r| if r == me { Vec::new() } else { filter_owned(&reads[me], &owner, r) }).collect();
        let owned = owned_by[me].clone();
        StaticShare {
            total_pairs: conduction.pairs(),
            heat_rate: vec![0.0; owned.len()],
            wall_rate: vec![0.0; owned.len()],
            send_buffers: send.iter().map(|l| Vec::with_capacity(l.len())).collect(),
            receive_buffers: receive.iter().map(|l| vec![0.0; l.len()]).collect(),
            send,
            receive,
            ghosts,
            gathered_order: owned_by.concat(),
            owned_counts: owned_by.iter().map(Vec::len).collect(),
            gathered: Vec::new(),
            owned,
            comm,
        }
    }

    /// Sends the owned temperatures other ranks read and stores the ones this rank reads.
    pub fn exchange_halo(&mut self, temperature: &mut [Real]) {
        for (buffer, list) in self.send_buffers.iter_mut().zip(&self.send) {
            buffer.clear();
            buffer.extend(list.iter().map(|&i| temperature[i]));
        }
        self.comm.exchange(&self.send_buffers, &mut self.receive_buffers);
        for (buffer, list) in self.receive_buffers.iter().zip(&self.receive) {
            for (&i, &t) in list.iter().zip(buffer) {
                temperature[i] = t;
            }
        }
    }

    /// Every material temperature from its owner, onto every rank.
    pub fn gather_temperatures(&mut self, temperature: &mut [Real]) {
        let local: Vec<Real> = self.owned.iter().map(|&i| temperature[i]).collect();
        self.gathered.resize(self.gathered_order.len(), 0.0);
        self.comm.gather_all(&local, &self.owned_counts, &mut self.gathered);
        for (&i, &t) in self.gathered_order.iter().zip(&self.gathered) {
            temperature[i] = t;
        }
    }

    /// Σ_i of the wall heat rates over every rank's rows: each rank's exact partial sum
    /// ([`ExactSum`]) is added up over the ranks in one all-reduce of integers, and the
    /// exact total rounds as on one process.
    pub fn wall_rate_sum(&mut self) -> Real {
        let mut words = ExactSum::of(&self.wall_rate).to_words();
        self.comm.sum(&mut words);
        ExactSum::from_words(&words).value()
    }

    /// Whether any rank says yes.
    pub fn any(&self, yes: bool) -> bool {
        self.comm.max(u64::from(yes)) > 0
    }

    /// Halo sizes: (particles this rank sends per step, particles it receives).
    pub fn halo_counts(&self) -> (usize, usize) {
        (self.send.iter().map(Vec::len).sum(), self.receive.iter().map(Vec::len).sum())
    }

    /// What each rank moves per step, in 8-byte values: [halo temperatures sent, halo
    /// temperatures received, words of the exact wall-heat sum's all-reduce], rank by rank (collective).
    pub fn exchange_by_rank(&self) -> Vec<[usize; 3]> {
        let (sent, received) = self.halo_counts();
        let mine = [sent as Real, received as Real, ExactSum::WORDS as Real];
        let size = self.comm.size();
        let mut all = vec![0.0; 3 * size];
        self.comm.gather_all(&mine, &vec![3; size], &mut all);
        all.chunks(3).map(|c| [c[0] as usize, c[1] as usize, c[2] as usize]).collect()
    }
}

fn filter_owned(list: &[usize], owner: &[usize], rank: usize) -> Vec<usize> {
    list.iter().copied().filter(|&k| owner[k] == rank).collect()
}

/// A stand-in transport for tests: `size` ranks as threads of this process.
#[cfg(test)]
pub(crate) mod threads {
    use std::sync::{Arc, Barrier, Mutex};

    use super::*;

    /// Shared mailboxes; every collective is two barriers around a copy.
    pub struct Board {
        size: usize,
        barrier: Barrier,
        slots: Mutex<Vec<Vec<Vec<Real>>>>,
        gathered: Mutex<Vec<Vec<Real>>>,
        bytes: Mutex<Vec<Vec<u8>>>,
        values: Mutex<Vec<u64>>,
        words: Mutex<Vec<Vec<i64>>>,
    }

    pub struct ThreadRank {
        pub board: Arc<Board>,
        pub rank: usize,
    }

    pub fn ranks(size: usize) -> Vec<ThreadRank> {
        let board = Arc::new(Board {
            size,
            barrier: Barrier::new(size),
            slots: Mutex::new(vec![vec![Vec::new(); size]; size]),
            gathered: Mutex::new(vec![Vec::new(); size]),
            bytes: Mutex::new(vec![Vec::new(); size]),
            values: Mutex::new(vec![0; size]),
            words: Mutex::new(vec![Vec::new(); size]),
        });
        (0..size).map(|rank| ThreadRank { board: board.clone(), rank }).collect()
    }

    impl Communicator for ThreadRank {
        fn rank(&self) -> usize {
            self.rank
        }
        fn size(&self) -> usize {
            self.board.size
        }
        fn exchange(&self, sends: &[Vec<Real>], receives: &mut [Vec<Real>]) {
            self.board.slots.lock().unwrap()[self.rank] = sends.to_vec();
            self.board.barrier.wait();
            let slots = self.board.slots.lock().unwrap();
            for (r, receive) in receives.iter_mut().enumerate() {
                receive.copy_from_slice(&slots[r][self.rank]);
            }
            drop(slots);
            self.board.barrier.wait();
        }
        fn gather_all(&self, local: &[Real], counts: &[usize], all: &mut [Real]) {
            assert_eq!(local.len(), counts[self.rank]);
            self.board.gathered.lock().unwrap()[self.rank] = local.to_vec();
            self.board.barrier.wait();
            all.copy_from_slice(&self.board.gathered.lock().unwrap().concat());
            self.board.barrier.wait();
        }
        fn gather_all_bytes(&self, local: &[u8], counts: &[usize], all: &mut [u8]) {
            assert_eq!(local.len(), counts[self.rank]);
            self.board.bytes.lock().unwrap()[self.rank] = local.to_vec();
            self.board.barrier.wait();
            all.copy_from_slice(&self.board.bytes.lock().unwrap().concat());
            self.board.barrier.wait();
        }
        fn max(&self, value: u64) -> u64 {
            self.board.values.lock().unwrap()[self.rank] = value;
            self.board.barrier.wait();
            let m = *self.board.values.lock().unwrap().iter().max().unwrap();
            self.board.barrier.wait();
            m
        }
        fn sum(&self, values: &mut [i64]) {
            self.board.words.lock().unwrap()[self.rank] = values.to_vec();
            self.board.barrier.wait();
            let all = self.board.words.lock().unwrap();
            for (k, v) in values.iter_mut().enumerate() {
                *v = all.iter().map(|w| w[k]).sum();
            }
            drop(all);
            self.board.barrier.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{PLATE, setup};
    use crate::{Diagnostics, Simulation};
    use sph_core::Vector;

    /// What a run ends with, as bits.
    fn bits(sim: &Simulation<2>) -> (Vec<u64>, u64, Vec<Diagnostics>, u64) {
        let t = sim.temperature().iter().map(|t| t.to_bits()).collect();
        (t, sim.wall_heat.to_bits(), sim.diagnostics.clone(), sim.step_count)
    }

    /// A 20 x 20 plate, one face adiabatic, on 1, 2, 3 and 4 ranks (threads standing in
    /// for processes), its operator stored and computed: every temperature, ghosts
    /// included, the wall heat and every record are bitwise those of the single-process
    /// run with the stored operator.
    #[test]
    fn a_static_scene_on_several_ranks_has_the_single_process_bits() {
        let stored = ["resolution.spacing=0.005", "walls.y_max={thermal=\"adiabatic\"}"];
        let mut alone = Simulation::new(setup::<2>(PLATE, &stored));
        alone.run(&mut []).unwrap();
        let expected = bits(&alone);
        assert!(expected.3 > 50 && alone.wall_heat > 0.0, "{} steps, wall heat {}", expected.3, alone.wall_heat);
        let computed = [&stored[..], &["conduction.operator=\"computed\""]].concat();
        for (size, overrides) in [1, 2, 3, 4].into_iter().flat_map(|n| [(n, &stored[..]), (n, &computed[..])]) {
            let ends: Vec<_> = std::thread::scope(|scope| {
                let runs: Vec<_> = threads::ranks(size)
                    .into_iter()
                    .map(|rank| {
                        scope.spawn(move || {
                            let mut sim = Simulation::new_on_ranks(setup::<2>(PLATE, overrides), Arc::new(rank));
                            let halo = sim.halo_counts();
                            sim.run(&mut []).unwrap();
                            (bits(&sim), halo)
                        })
                    })
                    .collect();
                runs.into_iter().map(|r| r.join().unwrap()).collect()
            });
            for (rank, (end, (sent, received))) in ends.iter().enumerate() {
                assert!(end == &expected, "{size} ranks, rank {rank}, {overrides:?}: differs from one process");
                // A slab border has 3 columns of 20 within the cubic spline's support (3 dx).
                assert_eq!(sent > &0 && received > &0, size > 1, "rank {rank} of {size}: {sent}, {received}");
            }
        }
    }

    /// A fluid's final state and every record, as bits.
    fn fluid_bits(sim: &Simulation<2>) -> (Vec<u64>, Vec<Diagnostics>, u64, u64) {
        let p = sim.particles();
        let values = p.position.iter().chain(&p.velocity).flat_map(|v| v.iter().copied());
        let all = values.chain(p.temperature.iter().copied()).map(|x| x.to_bits()).collect();
        (all, sim.diagnostics.clone(), sim.wall_heat.to_bits(), sim.step_count)
    }

    /// `case` with `overrides` on `size` ranks (threads standing in for processes).
    fn fluid_on_ranks(case: &str, overrides: &[&str], size: usize) -> Vec<(Vec<u64>, Vec<Diagnostics>, u64, u64)> {
        std::thread::scope(|scope| {
            let runs: Vec<_> = threads::ranks(size)
                .into_iter()
                .map(|rank| {
                    scope.spawn(move || {
                        let setup = setup::<2>(case, overrides);
                        let mut sim = Simulation::new_on_ranks(setup, Arc::new(rank));
                        sim.run(&mut []).unwrap();
                        // Each rank computed rows and gathered the others' (the pair loops were shared).
                        let exchange = sim.exchange_by_rank();
                        assert!(exchange.len() == size && exchange.iter().all(|e| e[0] > 0 && e[1] > e[0] / size));
                        fluid_bits(&sim)
                    })
                })
                .collect();
            runs.into_iter().map(|r| r.join().unwrap()).collect()
        })
    }

    /// The dam break (continuity density, renormalised δ-SPH, particle shifting, free
    /// surface, free-slip walls) and the Peacock cavity (eq. 10, the viscosity switch,
    /// conduction through fixed-temperature walls, in both forms) at coarse resolution on 2 and 3 ranks:
    /// every position, velocity and temperature, the wall heat and every record are
    /// bitwise those of the single-process run, on every rank.
    #[test]
    fn a_fluid_on_several_ranks_has_the_single_process_bits() {
        let dam_break = include_str!("../../../cases/dam-break/dam-break.toml");
        let peacock = include_str!("../../../cases/peacock-cavity/peacock-cavity.toml");
        let peacock_sets = ["resolution.spacing=0.1", "time.end=200.0", "time.output_interval=50.0"];
        let standard = [&peacock_sets[..], &["conduction.form=\"standard\""]].concat();
        let scenes: [(&str, &[&str]); 3] = [
            (dam_break, &["resolution.spacing=0.005715", "time.end=0.4", "time.output_interval=0.1"]),
            (peacock, &peacock_sets),
            // The standard conduction form reads a density of its own pass.
            (peacock, &standard),
        ];
        for (case, overrides) in scenes {
            let mut alone = Simulation::new(setup::<2>(case, overrides));
            alone.run(&mut []).unwrap();
            assert!(alone.status.is_completed() && alone.step_count > 100, "{:?} {}", alone.status, alone.step_count);
            let expected = fluid_bits(&alone);
            for size in [2, 3] {
                for (rank, end) in fluid_on_ranks(case, overrides, size).iter().enumerate() {
                    assert!(
                        end == &expected,
                        "{} on {size} ranks, rank {rank}: differs from one process",
                        alone.scene().name
                    );
                }
            }
        }
    }

    /// Slabs follow the longest axis, never split a slab, and balance the counts.
    #[test]
    fn slabs_cut_the_longest_axis_into_equal_counts() {
        // 40 x 10 lattice at spacing 1, support 2: 20 slabs of 20 particles along x.
        let positions: Vec<Vector<2>> =
            (0..400).map(|k| Vector::<2>::new((k / 10) as Real, (k % 10) as Real)).collect();
        for size in [1, 2, 3, 4] {
            let owner = slab_owners(&positions, 2.0, size);
            let counts: Vec<usize> = (0..size).map(|r| owner.iter().filter(|&&o| o == r).count()).collect();
            let (least, most) = (*counts.iter().min().unwrap(), *counts.iter().max().unwrap());
            assert!(most - least <= 20, "{size} ranks: {counts:?}");
            // Ranks rise with x, and one slab (same x / 2) never spans two ranks.
            for k in 1..400 {
                let (a, b) = (positions[k - 1], positions[k]);
                if (a.x / 2.0).floor() == (b.x / 2.0).floor() {
                    assert_eq!(owner[k - 1], owner[k]);
                } else {
                    assert!(owner[k - 1] <= owner[k]);
                }
            }
        }
    }
}

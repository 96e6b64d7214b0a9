//! Ghost weights. Wall ghosts sit on the lattice, one per dx^D, but stand for fluid of
//! number density n_w = ρ_w/m. Every sum Σ_j f_j over neighbours approximates
//! ∫ f n dV, so a ghost counts w = n_w/n0 = ρ_w/ρ0 times in the density sum, the
//! pressure and viscous terms (through its ∇W) and the conduction coefficient. Where
//! `fluid.hydrostatic_start` compressed the lattice, a ghost's own lattice already has
//! c_g n0, and w = ρ_w/(ρ0 c_g).
//!
//! Without this, fluid compressed to 2.5 ρ0 (the paper's Table 1 runs) sees a wall of
//! lattice density, i.e. a wall pressure p_w/n_w² · n0 only 0.4 of the fluid's, and is
//! sucked through all the ghost layers. With it, the wall continues the fluid's own
//! pressure gradient at any compression. The weights come from the ghost states of the
//! previous evaluation (the ghost state itself needs the fluid pressures) and serve the
//! whole evaluation, so the pressure force stays the gradient of the elastic energy; the
//! energy a change of weight adds is booked as wall work ([`weight_change_work`]).

use rayon::prelude::*;
use sph_core::Real;
use sph_neighbours::NeighbourLists;

use crate::eos::EquationOfState;
use crate::geometry::for_each_row_block;

/// w = ρ_w/(ρ0 c_g): how many lattice particles a ghost of density ρ_w stands for, on a
/// lattice of `lattice_density` = c_g times the even one's number density.
#[inline]
pub fn weight(density: Real, reference_density: Real, lattice_density: Real) -> Real {
    density / (reference_density * lattice_density)
}

/// Scales each ghost pair's (∂W/∂r)/r by the ghost's weight, which carries w into the
/// pressure (both halves), viscous and wall-work terms at once.
pub fn scale_gradients(gradient_over_r: &mut [Real], lists: &NeighbourLists, first_ghost: usize, weights: &[Real]) {
    if gradient_over_r.is_empty() {
        return;
    }
    for_each_row_block(gradient_over_r, &lists.offsets, |rows, piece, base| {
        for i in rows {
            let start = lists.offsets[i] - base;
            for (g, &j) in piece[start..].iter_mut().zip(lists.of(i)) {
                if j as usize >= first_ghost {
                    *g *= weights[j as usize - first_ghost];
                }
            }
        }
    });
}

/// The elastic energy a change of ghost weight adds to the fluid with summation density,
/// J (2D: J/m): Σ_i m_i [e(ρ_i) − e(ρ_i − m_i Δn_i)], Δn_i = Σ_g Δw_g W_ig (`change`).
/// Exact, not linearised: the weights jitter with the acoustic noise and a linearised
/// sum drifts. Summed in particle order: the same on any thread count.
pub fn weight_change_work(
    change: &[Real],
    mass: &[Real],
    density: &[Real],
    temperature: &[Real],
    eos_of: impl Fn(usize) -> EquationOfState + Sync,
) -> Real {
    (0..change.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            if change[i] == 0.0 {
                return 0.0;
            }
            let (m, t) = (mass[i], temperature[i]);
            let eos = eos_of(i);
            m * (eos.elastic_energy(density[i], t) - eos.elastic_energy(density[i] - m * change[i], t))
        })
        .collect::<Vec<Real>>()
        .iter()
        .sum()
}

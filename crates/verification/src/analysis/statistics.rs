//! Rank correlation, observed orders of convergence and Pareto fronts.

use sph_core::Real;

/// Kendall's rank correlation τ of the pairs (ties count zero).
pub fn kendall_tau(points: &[(Real, Real)]) -> Real {
    let n = points.len();
    let mut score = 0.0;
    for a in 0..n {
        for b in a + 1..n {
            let s = (points[b].0 - points[a].0).signum() * (points[b].1 - points[a].1).signum();
            score += if s.is_nan() { 0.0 } else { s };
        }
    }
    if n < 2 { 0.0 } else { score / (n * (n - 1) / 2) as Real }
}

/// The observed order of convergence between two errors at spacings a factor
/// `refinement` apart: log(coarse/fine)/log(refinement).
pub fn observed_order(coarse: Real, fine: Real, refinement: Real) -> Real {
    (coarse / fine).ln() / refinement.ln()
}

/// Indices of the points (cost, error) that no other point beats in both, by cost. An
/// error counts as better only by more than 1e-9 relative, so runs whose results agree
/// to rounding are not both on the front.
pub fn pareto_front(points: &[(Real, Real)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    let mut front = Vec::new();
    let mut best = Real::INFINITY;
    for i in order {
        if points[i].1 < best * (1.0 - 1e-9) {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tau_order_and_front() {
        assert_eq!(kendall_tau(&[(1.0, 3.0), (2.0, 2.0), (3.0, 1.0)]), -1.0);
        assert_eq!(kendall_tau(&[(1.0, 1.0), (2.0, 3.0), (3.0, 2.0)]), 1.0 / 3.0);
        assert!((observed_order(4.0, 1.0, 2.0) - 2.0).abs() < 1e-12);
        // (1, 5) and (2, 1) are on the front; (3, 2) is beaten by (2, 1), (1.5, 5) by (1, 5).
        assert_eq!(pareto_front(&[(3.0, 2.0), (1.0, 5.0), (2.0, 1.0), (1.5, 5.0)]), vec![1, 2]);
    }
}

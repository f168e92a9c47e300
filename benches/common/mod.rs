//! The plant every bench runs on, defined once: the two-state (α, q) model of the
//! supercavitating vehicle (docs/vehicle-model.md), input δ_c, output q, discretised by ZOH at
//! 1 ms. Included by each bench with `mod common;`.

use poilc_rs::StateSpace;

pub mod floor;

/// The HSSV model from its physical constants (m = 22, I = 5.1847, u = 77):
/// A = [−0.84546 0.99224; −195.340 −1.79393], B = [−1.69092; 603.777] to six digits.
/// `paper_consistent` flips the sign of every force term in the α̇ row (the reading with the
/// properties the paper states: NMP, indefinite G + Gᵀ): A = [0.84546 1.00776; −195.340
/// −1.79393], B = [1.69092; 603.777].
pub fn hssv(paper_consistent: bool) -> StateSpace {
    let (rho, u, rn, cx0, sigma) = (998.2, 77.0, 0.0191, 0.82, 0.03);
    let (m, iyy, l) = (22.0, 5.1847, 1.8);
    let (xc, xf) = (17.0 / 28.0 * l, 11.0 / 28.0 * l);
    let kc = 0.5 * rho * u * u * std::f64::consts::PI * rn * rn * cx0 * (1.0 + sigma);
    let kf = 0.5 * kc;
    let s = if paper_consistent { -1.0 } else { 1.0 };
    let a = [-s * kf / (m * u), 1.0 - s * kf * xf / (m * u * u), -xf * kf / iyy, -xf * xf * kf / (iyy * u)];
    let b = [-s * kc / (m * u), xc * kc / iyy];
    StateSpace::siso_from_continuous(&a, &b, &[0.0, 1.0], 0.0, 1e-3).unwrap()
}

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
    let (a, b) = hssv_continuous(paper_consistent);
    StateSpace::siso_from_continuous(&a, &b, &[0.0, 1.0], 0.0, 1e-3).unwrap()
}

/// The continuous-time (A, B) of [`hssv`] (C = [0, 1], D = 0), A row-major.
pub fn hssv_continuous(paper_consistent: bool) -> ([f64; 4], [f64; 2]) {
    let (rho, u, rn, cx0, sigma) = (998.2, 77.0, 0.0191, 0.82, 0.03);
    let (m, iyy, l) = (22.0, 5.1847, 1.8);
    let (xc, xf) = (17.0 / 28.0 * l, 11.0 / 28.0 * l);
    let kc = 0.5 * rho * u * u * std::f64::consts::PI * rn * rn * cx0 * (1.0 + sigma);
    let kf = 0.5 * kc;
    let s = if paper_consistent { -1.0 } else { 1.0 };
    let a = [-s * kf / (m * u), 1.0 - s * kf * xf / (m * u * u), -xf * kf / iyy, -xf * xf * kf / (iyy * u)];
    let b = [-s * kc / (m * u), xc * kc / iyy];
    (a, b)
}

/// r of eq. 63 on the grid t = (i + 1)·1 ms, i = 0 … n−1 (relative degree 1): the pitch-rate
/// command 0.2 (1 + sin(2π t/5 − π/2)) for t ≤ 5 s, then 0.
#[allow(dead_code)] // not every bench that includes this module uses it
pub fn pitch_rate_command(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = (i + 1) as f64 * 1e-3;
            if t <= 5.0 {
                0.2 * (1.0 + (std::f64::consts::TAU * t / 5.0 - std::f64::consts::FRAC_PI_2).sin())
            } else {
                0.0
            }
        })
        .collect()
}

//! # poilc_rs
//!
//! Parameter-optimal iterative learning control on lifted linear systems (Yahyazadeh &
//! Ranjbar Noei, Robotica 2014), as a pure-Rust core. Each module is one idea:
//!
//! * [`plant`]: the discrete LTI plant (eq. 3), relative degree (eq. 6), Markov parameters and
//!   the lifted simulation Y = G U + d (eqs. 11–14);
//! * [`lifted`]: the lifted operator G and Gᵀ, matrix-free or dense;
//! * [`spectral`]: S², λ_min and λ_max of G + Gᵀ with guaranteed brackets (eq. 28), from
//!   Lanczos ([`spectral::lanczos`]) and the Toeplitz symbol ([`spectral::symbol`]), certified
//!   by inertia counts ([`spectral::inertia`]): [`spectral::inertia::state_space`] on the
//!   realisation, O(N) a count, or [`spectral::inertia::levinson`] on the Markov parameters,
//!   O(N²); dense ([`spectral::dense`]) for checks and small N;
//! * [`uncertainty`]: the perturbed plants of eq. 65 and the measure μ of eqs. 53–55;
//! * [`filters`]: the learning filters of industrial ILC, U_{j+1} = Q (U_j + L E_j) with L a
//!   filter (P/PD-type), γ G⁻¹ or β Gᵀ, and the lifted maps Q (I − L G) that decide convergence;
//! * [`laws`]: the learning laws (eqs. 8, 10, 23, 26–30, 48 and the baselines);
//! * [`norm_optimal`]: the exact O(N)-per-trial norm-optimal ILC update (Riccati sweeps);
//! * [`constrained`]: constrained ILC, one sparse state-space QP per trial (input, rate and
//!   output limits) solved by the Clarabel interior-point method;
//! * [`noise`]: the measurement noise of §4.2 (situations 1–3), counter-based and seeded;
//! * [`trials`]: the trial loop with its per-trial certificate (eqs. 31, 37) and the learner;
//! * [`sweep`]: batches of runs over perturbed plants (eq. 65), laws and noise seeds, on all cores;
//! * [`batch`]: several runs of a sweep in the SIMD lanes of one core (struct of arrays over runs).
//!
//! The Python binding lives in `python/` and is compiled only with the `python` feature.

pub mod batch;
pub mod constrained;
pub mod convergence;
pub mod error;
pub mod filters;
pub mod laws;
pub mod lifted;
pub mod noise;
pub mod norm_optimal;
pub mod plant;
pub mod spectral;
pub mod sweep;
pub mod trials;
pub mod uncertainty;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use lifted::{LiftedOperator, LinearOperator, Method, Products};
pub use plant::StateSpace;

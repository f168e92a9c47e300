//! # poilc_rs
//!
//! Parameter-optimal iterative learning control on lifted linear systems (Yahyazadeh &
//! Ranjbar Noei, Robotica 2014), as a pure-Rust core. Each module is one idea:
//!
//! * [`plant`]: the discrete LTI plant (eq. 3), relative degree (eq. 6), Markov parameters and
//!   the lifted simulation Y = G U + d (eqs. 11–14);
//! * [`lifted`]: the lifted operator G and Gᵀ, matrix-free or dense;
//! * [`norm_optimal`]: the exact O(N)-per-trial norm-optimal ILC update (Riccati sweeps);
//!
//! The Python binding lives in `python/` and is compiled only with the `python` feature.

pub mod error;
pub mod lifted;
pub mod norm_optimal;
pub mod plant;
pub mod spectral;
pub mod uncertainty;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use lifted::{LiftedOperator, LinearOperator, Method};
pub use plant::StateSpace;
pub mod laws;
pub mod noise;
pub mod trials;
pub mod sweep;

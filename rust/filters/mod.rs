//! The learning filters of industrial ILC, as lifted operators on signals of N samples.
//!
//! Every law here has the one form (Bristow, Tharayil & Alleyne, "A survey of iterative
//! learning control", IEEE Control Systems Magazine 26(3), 2006, eq. 5 in lifted form)
//!
//! ```text
//! U_{j+1} = Q (U_j + L E_j)                                               (F1)
//! ```
//!
//! with E_j = r − Y_j the error of trial j in the crate's alignment (row i of G is the output
//! y(l+i), l the relative degree, so the classic one-step lead of Arimoto's law is already in
//! G) and the learning operator L one of
//!
//! * a discrete LTI filter F(z) = b(z)/a(z), causal or advanced by a lead ([`filter`]); the P-type
//!   and PD-type laws are L(z) = k_p and L(z) = k_p + k_d (1 − z⁻¹) ([`update`]);
//! * γ G⁻¹, the model's lifted inverse by recursion ([`inverse`]);
//! * β Gᵀ, the fixed-step gradient direction; for an LTI plant Gᵀ = R G R (time reversal),
//!   which is what makes it measurable without a model ([`gradient`]);
//!
//! and Q = I, a causal filter or a zero-phase filter (Fᵀ F, or F Fᵀ in the other order). The
//! model-free laws measure β Gᵀ E_j (and G p) on the plant by experiments instead
//! ([`model_free`]). The gradient-type laws take an error and a change weight, with which Gᵀ
//! becomes the weighted adjoint G* = R⁻¹ Gᵀ Q ([`weights`]). Each learning operator is a [`LinearOperator`] with its
//! transpose, so that the maps that govern convergence,
//!
//! ```text
//! U_{j+1} − U_∞ = Q (I − L G) (U_j − U_∞),    E_{j+1} = (I − G L) E_j  (Q = I),   (F2)
//! ```
//!
//! are operators too ([`update::InputMap`], [`update::ErrorMap`]), ready for the certified norm
//! brackets of the convergence analysis. Nothing here forms an N×N matrix except the `to_dense`
//! oracles, which are refused beyond [`crate::lifted::DENSE_MAX_DIM`].
//!
//! [`LinearOperator`]: crate::lifted::LinearOperator

pub mod filter;
pub mod gradient;
pub mod inverse;
pub mod model_free;
pub mod update;
pub mod weights;

pub use filter::{Filter, FilterMode, FilterOperator};
pub use gradient::{time_reversed_response, Adjoint, Scaled};
pub use inverse::{InverseModel, MINIMUM_PHASE_MARGIN};
pub use model_free::{AfterAdjoint, ModelFreeMethod, ModelFreeState, ModelFreeStep};
pub use update::{pd_coefficients, q_operator, ErrorMap, FilteredUpdate, InputMap};
pub use weights::{SampleWeights, WeightedNorms};

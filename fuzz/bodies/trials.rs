//! Any law, any small model and plant, any reference, noise and options: `Law::new`,
//! `run_trials` and the hardware `Learner` return Ok or Err, never panic, and an Ok history
//! is finite with consistent lengths.
//!
//! Shared by the cargo-fuzz target `fuzz_targets/trials.rs` and the seeded smoke test
//! `fuzz/smoke.rs` that `cargo test` runs.

use arbitrary::Arbitrary;
use poilc_rs::laws::{FSign, InitialF, Law, LawKind, PlantConstants, Psi};
use poilc_rs::lifted::{LiftedOperator, Method};
use poilc_rs::noise::MeasurementNoise;
use poilc_rs::plant::Simulation;
use poilc_rs::trials::{run_trials, Learner, Plant, TrialOptions};
use poilc_rs::StateSpace;

#[derive(Arbitrary, Debug)]
pub struct Input {
    kind: u8,
    w: f64,
    gain: f64,
    input_weight: f64,
    u_max: Option<f64>,
    psi_model: bool,
    f0: u8,
    f0_value: f64,
    flipped: bool,
    constants: (f64, f64, f64),
    model_markov: Option<(Vec<f64>, bool)>,
    a: [f64; 4],
    b: [f64; 2],
    c: [f64; 2],
    d: f64,
    plant_scale: Option<f64>,
    horizon: u8,
    reference: Vec<f64>,
    u0: Option<Vec<f64>>,
    free_response: Vec<f64>,
    noise_kind: u8,
    noise_values: Vec<f64>,
    noise_numbers: (f64, f64, f64, f64),
    seed: u64,
    same_every_trial: bool,
    trials: u8,
    tol: Option<f64>,
    record_outputs: bool,
    measured: Vec<f64>,
}

fn law(input: &Input) -> poilc_rs::Result<Law> {
    let (s2, lambda_max, lambda_min) = input.constants;
    let kind = match input.kind % 5 {
        0 => LawKind::PType { gain: input.gain },
        1 => LawKind::OwensFeng { w: input.w },
        2 => LawKind::Gradient { w: input.w },
        3 => LawKind::NormOptimal { w: input.w, input_weight: input.input_weight },
        _ => LawKind::Adaptive {
            w: input.w,
            psi: if input.psi_model { Psi::Model } else { Psi::Norm },
            f0: match input.f0 % 3 {
                0 => InitialF::MinusLambdaMax,
                1 => InitialF::MinusLambdaMin,
                _ => InitialF::Value(input.f0_value),
            },
            f_sign: if input.flipped { FSign::Flipped } else { FSign::Printed },
            constants: PlantConstants::new(s2, lambda_max, lambda_min)?,
        },
    };
    Law::new(kind, input.u_max)
}

/// `values` cut or zero-padded to `n`.
fn fit(values: &[f64], n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().take(n).collect();
    v.resize(n, 0.0);
    v
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The property: never a panic; what comes back Ok is finite and consistent.
pub fn check(input: Input) {
    let Ok(law) = law(&input) else { return };
    let n = 1 + input.horizon as usize % 48;
    let Ok(state_space) = StateSpace::siso(&input.a, &input.b, &input.c, input.d, None) else { return };
    let model = match &input.model_markov {
        Some((g, dense)) => LiftedOperator::from_markov(&fit(g, n), if *dense { Method::Dense } else { Method::Fft }),
        None => LiftedOperator::from_plant(&state_space, n),
    };
    let Ok(model) = model else { return };
    let plant_op = match input.plant_scale {
        Some(s) => {
            let scaled: Vec<f64> = model.markov_blocks().unwrap().iter().map(|g| g * s).collect();
            LiftedOperator::from_markov(&scaled, Method::Fft)
        }
        None => LiftedOperator::from_markov(model.markov_blocks().unwrap(), Method::Dense),
    };
    let Ok(plant_op) = plant_op else { return };
    let reference = fit(&input.reference, n);
    let d = fit(&input.free_response, n);
    let u0 = input.u0.as_ref().map(|u| fit(u, n));
    let trials = input.trials as usize % 40;
    let (q1, q2, q3, q4) = input.noise_numbers;
    let noise = match input.noise_kind % 5 {
        0 => MeasurementNoise::None,
        1 => MeasurementNoise::Fixed(fit(&input.noise_values, n)),
        2 => {
            let rows = 1 + input.noise_values.len() / n.max(1);
            MeasurementNoise::PerTrial { values: fit(&input.noise_values, rows * n), rows }
        }
        3 => MeasurementNoise::Sinusoid { amplitude: q1, frequency: q2, phase: q3, phase_step: q4 },
        _ => MeasurementNoise::Gaussian { variance: q1, seed: input.seed, same_every_trial: input.same_every_trial },
    };
    // The seed's low bit picks the plant's simulation, so that the corpus keeps its meaning.
    let simulation = if input.seed & 1 == 1 { Simulation::Chunked } else { Simulation::Sequential };
    let options = TrialOptions { trials, tol: input.tol, record_outputs: input.record_outputs, run_in: 0, simulation };
    let plant = Plant { operator: &plant_op, free_response: &d };
    if let Ok(h) = run_trials(&model, &plant, &reference, &law, u0.as_deref(), &noise, &options) {
        let k = h.ratio.len();
        assert!(k <= trials);
        assert_eq!(h.error_norm.len(), k + 1);
        assert_eq!(h.theorem_held.len(), k);
        assert!(finite(&h.error_norm) && finite(&h.ratio));
        for v in [&h.beta, &h.rho_squared, &h.cost, &h.f, &h.psi, &h.phi].into_iter().flatten() {
            assert_eq!(v.len(), k);
            assert!(finite(v));
        }
        for v in [&h.final_input, &h.final_output, &h.final_error] {
            assert_eq!(v.len(), n);
            assert!(finite(v));
        }
        if let Some(o) = &h.outputs {
            assert_eq!(o.len(), (k + 1) * n);
            assert!(finite(o));
        }
    }
    if let Ok(mut learner) = Learner::new(&model, &reference, &law, u0.as_deref()) {
        let _ = learner.restore(input.seed as usize % 7, &fit(&input.measured, n), input.f0_value);
        for chunk in 0..3 {
            let y = fit(input.measured.get(chunk * n..).unwrap_or(&[]), n);
            if learner.update(&model, &y).is_err() {
                break;
            }
            assert!(finite(learner.next_input()));
        }
    }
}

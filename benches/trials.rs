//! 300 trials of each learning law for the 2-state (paper-consistent HSSV) plant, recursion
//! form, at N = 1000, 5000, 20 000, 10⁵ and 10⁶. Run: `cargo bench --bench trials`
//! (`cargo bench --bench trials -- N=5000` for one size).
//!
//! Every row does the work it names: before it is timed, each row runs once and must stop
//! after all 300 updates (`StopReason::Trials`), else the bench panics, so no row can time a
//! run that stopped early. Hence the cases: P-type with γ = 10⁻³ (γ = 0.5 diverges after 3
//! trials, γ = 10⁻² after 10 at N ≥ 10⁵) and the adaptive law with Ψ = E GᵀG E on the
//! *physical* preset (`adaptive_model_physical`: on the paper-consistent plant it diverges
//! within 29–284 trials whatever F_0, the sign rule or w). Each group also times the n = 2
//! floor of `benches/floor.rs` (`floor_latency_n2`: one bare recursion of N samples), so a
//! trial reads as a multiple of it in the same run.

use criterion::{criterion_group, criterion_main, Criterion};
use poilc_rs::filters::ModelFreeMethod;
use poilc_rs::laws::{FSign, InitialF, Law, LawKind, PlantConstants, Psi};
use poilc_rs::lifted::LiftedOperator;
use poilc_rs::noise::{fill_standard_normal, MeasurementNoise};
use poilc_rs::plant::Simulation;
use poilc_rs::spectral::{spectral_bounds, SpectralMethod, SpectralOptions};
use poilc_rs::trials::{run_trials, Plant, StopReason, TrialOptions};

mod common;

const SIZES: [usize; 5] = [1_000, 5_000, 20_000, 100_000, 1_000_000];

/// The model's constants (S², λ_max, λ_min); they only set the law's numbers, not its cost: a
/// short matrix-free run.
fn constants(model: &LiftedOperator) -> PlantConstants {
    let options = SpectralOptions {
        method: SpectralMethod::MatrixFree,
        max_iterations: 60,
        inertia_max_dim: 0,
        ..Default::default()
    };
    let b = spectral_bounds(model, &options).unwrap();
    PlantConstants::new(b.s2.estimate, b.lambda_max.estimate, b.lambda_min.estimate).unwrap()
}

fn trials(c: &mut Criterion) {
    let plant = common::hssv(true);
    let physical = common::hssv(false);
    for n in SIZES {
        let model = LiftedOperator::from_plant(&plant, n).unwrap();
        let d = plant.free_response(&[0.0, 0.1], n).unwrap();
        let physical_model = LiftedOperator::from_plant(&physical, n).unwrap();
        let physical_d = physical.free_response(&[0.0, 0.1], n).unwrap();
        let reference = common::pitch_rate_command(n);
        let constants_paper = constants(&model);
        let constants_physical = constants(&physical_model);
        let adaptive_model = |constants| LawKind::Adaptive {
            w: 1.0,
            psi: Psi::Model,
            f0: InitialF::MinusLambdaMax,
            f_sign: FSign::Printed,
            constants,
        };
        let model_free = LawKind::ModelFree { step: None, method: ModelFreeMethod::ConjugateGradient };
        let p = Plant { operator: &model, free_response: &d };
        let p_physical = Plant { operator: &physical_model, free_response: &physical_d };
        let quiet = MeasurementNoise::None;
        let noise = MeasurementNoise::Gaussian { variance: 0.005, seed: 1, same_every_trial: false };
        let cases = [
            ("ptype", LawKind::PType { gain: 1e-3 }, &quiet, false),
            ("owens_feng", LawKind::OwensFeng { w: 1.0 }, &quiet, false),
            ("adaptive_norm", LawKind::adaptive_as_printed(1.0, constants_paper), &quiet, false),
            ("adaptive_model_physical", adaptive_model(constants_physical), &quiet, true),
            ("gradient", LawKind::Gradient { w: 1.0 }, &quiet, false),
            ("norm_optimal", LawKind::NormOptimal { w: 1.0, input_weight: 0.0 }, &quiet, false),
            ("owens_feng_gaussian_noise", LawKind::OwensFeng { w: 1.0 }, &noise, false),
            ("model_free", model_free.clone(), &quiet, false),
            ("model_free_gaussian_noise", model_free, &noise, false),
        ];
        // The default simulation: chunked from CHUNKED_MIN_SAMPLES samples on, as run_trials runs.
        let options =
            TrialOptions { trials: 300, tol: None, record_outputs: false, run_in: 0, simulation: Simulation::Auto };
        let mut group = c.benchmark_group(format!("trials_300/N={n}"));
        group.sample_size(10);
        if n >= 100_000 {
            group.measurement_time(std::time::Duration::from_secs(20));
        }
        for (name, kind, noise, on_physical) in cases {
            let law = Law::new(kind, None).unwrap();
            let (model, p) = if on_physical { (&physical_model, &p_physical) } else { (&model, &p) };
            let run = || run_trials(model, p, &reference, &law, None, noise, &options).unwrap();
            let ran = run();
            assert!(
                ran.stop == StopReason::Trials && ran.error_norm.len() == options.trials + 1,
                "trials_300/N={n}/{name} stops after {} updates ({:?}): it would not time 300 trials",
                ran.error_norm.len() - 1,
                ran.stop
            );
            group.bench_function(name, |bch| bch.iter(run));
        }
        // One trial's N standard normal draws alone (the block kernel the noisy rows use), so the
        // noise's share of a trial reads off the same run (issue 19 item 6: at most a fifth).
        let mut draws = vec![0.0; n];
        group.bench_function("gaussian_draws_one_trial", |bch| {
            bch.iter(|| fill_standard_normal(0x5EED, 0, std::hint::black_box(&mut draws)))
        });
        common::floor::bench_latency_n2(&mut group, n);
        group.finish();
    }
}

criterion_group!(benches, trials);
criterion_main!(benches);

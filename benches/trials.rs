//! 300 trials of each learning law for the 2-state (paper-consistent HSSV) plant, recursion
//! form, at N = 1000, 5000, 20 000, 10⁵ and 10⁶. Run: `cargo bench --bench trials`
//! (`cargo bench --bench trials -- N=5000` for one size).

use criterion::{criterion_group, criterion_main, Criterion};
use poilc_rs::laws::{FSign, InitialF, Law, LawKind, PlantConstants, Psi};
use poilc_rs::lifted::LiftedOperator;
use poilc_rs::noise::MeasurementNoise;
use poilc_rs::spectral::{spectral_bounds, SpectralMethod, SpectralOptions};
use poilc_rs::trials::{run_trials, Plant, TrialOptions};

mod common;

const SIZES: [usize; 5] = [1_000, 5_000, 20_000, 100_000, 1_000_000];

fn trials(c: &mut Criterion) {
    let plant = common::hssv(true);
    for n in SIZES {
        let model = LiftedOperator::from_plant(&plant, n).unwrap();
        let d = plant.free_response(&[0.0, 0.1], n).unwrap();
        let reference: Vec<f64> = (0..n)
            .map(|i| {
                let t = (i + 1) as f64 * 1e-3;
                if t <= 5.0 {
                    0.2 * (1.0 + (std::f64::consts::TAU * t / 5.0 - std::f64::consts::FRAC_PI_2).sin())
                } else {
                    0.0
                }
            })
            .collect();
        // The constants only set the law's numbers, not its cost: a short matrix-free run.
        let options = SpectralOptions {
            method: SpectralMethod::MatrixFree,
            max_iterations: 60,
            inertia_max_dim: 0,
            ..Default::default()
        };
        let b = spectral_bounds(&model, &options).unwrap();
        let constants = PlantConstants::new(b.s2.estimate, b.lambda_max.estimate, b.lambda_min.estimate).unwrap();
        let laws = [
            ("ptype", LawKind::PType { gain: 0.5 }),
            ("owens_feng", LawKind::OwensFeng { w: 1.0 }),
            ("adaptive_norm", LawKind::adaptive_as_printed(1.0, constants)),
            (
                "adaptive_model",
                LawKind::Adaptive {
                    w: 1.0,
                    psi: Psi::Model,
                    f0: InitialF::MinusLambdaMax,
                    f_sign: FSign::Printed,
                    constants,
                },
            ),
            ("gradient", LawKind::Gradient { w: 1.0 }),
            ("norm_optimal", LawKind::NormOptimal { w: 1.0, input_weight: 0.0 }),
        ];
        let p = Plant { operator: &model, free_response: &d };
        let options = TrialOptions { trials: 300, tol: None, record_outputs: false, run_in: 0 };
        let mut group = c.benchmark_group(format!("trials_300/N={n}"));
        group.sample_size(10);
        if n >= 100_000 {
            group.measurement_time(std::time::Duration::from_secs(20));
        }
        for (name, kind) in laws {
            let law = Law::new(kind, None).unwrap();
            group.bench_function(name, |bch| {
                bch.iter(|| run_trials(&model, &p, &reference, &law, None, &MeasurementNoise::None, &options).unwrap())
            });
        }
        let law = Law::new(LawKind::OwensFeng { w: 1.0 }, None).unwrap();
        let noise = MeasurementNoise::Gaussian { variance: 0.005, seed: 1, same_every_trial: false };
        group.bench_function("owens_feng_gaussian_noise", |bch| {
            bch.iter(|| run_trials(&model, &p, &reference, &law, None, &noise, &options).unwrap())
        });
        group.finish();
    }
}

criterion_group!(benches, trials);
criterion_main!(benches);

//! 300 trials of each learning law at N = 5000 for the 2-state (paper-consistent HSSV) plant,
//! recursion form. Run: `cargo bench --bench trials`.

use criterion::{criterion_group, criterion_main, Criterion};
use poilc_rs::laws::{FSign, InitialF, Law, LawKind, PlantConstants, Psi};
use poilc_rs::lifted::{LiftedOperator, LinearOperator};
use poilc_rs::noise::MeasurementNoise;
use poilc_rs::trials::{run_trials, Plant, TrialOptions};
use poilc_rs::StateSpace;

const N: usize = 5_000;

fn hssv() -> StateSpace {
    let a = [0.84546, 1.00776, -195.340, -1.79393];
    let b = [1.69092, 603.777];
    StateSpace::from_continuous(&a, &b, &[0.0, 1.0], 0.0, 1e-3).unwrap()
}

/// Largest eigenvalue of a symmetric operator by power iteration (setup only; the timing does
/// not depend on the constants' accuracy).
fn power(apply: impl Fn(&[f64], &mut [f64]), iterations: usize) -> f64 {
    let mut x: Vec<f64> = (0..N).map(|i| 1.0 + (i as f64 * 0.37).sin()).collect();
    let mut y = vec![0.0; N];
    let mut lambda = 0.0;
    for _ in 0..iterations {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        x.iter_mut().for_each(|v| *v /= norm);
        apply(&x, &mut y);
        lambda = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        std::mem::swap(&mut x, &mut y);
    }
    lambda
}

fn trials(c: &mut Criterion) {
    let plant = hssv();
    let model = LiftedOperator::from_plant(&plant, N).unwrap();
    let d = plant.free_response(&[0.0, 0.1], N).unwrap();
    let reference: Vec<f64> = (0..N)
        .map(|i| {
            let t = (i + 1) as f64 * 1e-3;
            if t <= 5.0 { 0.2 * (1.0 + (std::f64::consts::TAU * t / 5.0 - std::f64::consts::FRAC_PI_2).sin()) } else { 0.0 }
        })
        .collect();
    let s2 = power(|x, y| { let mut t = vec![0.0; N]; model.apply(x, &mut t); model.apply_transpose(&t, y); }, 200);
    let sym_apply = |x: &[f64], y: &mut [f64]| {
        let mut t = vec![0.0; N];
        model.apply(x, y);
        model.apply_transpose(x, &mut t);
        y.iter_mut().zip(&t).for_each(|(a, b)| *a += b);
    };
    let lambda_max = power(sym_apply, 200);
    let shifted = power(|x, y| { sym_apply(x, y); y.iter_mut().zip(x).for_each(|(a, b)| *a = lambda_max * b - *a); }, 400);
    let lambda_min = lambda_max - shifted;
    let constants = PlantConstants::new(s2, lambda_max, lambda_min).unwrap();
    println!("constants: S² ≈ {s2:.6e}, λ_max ≈ {lambda_max:.6e}, λ_min ≈ {lambda_min:.6e}");
    let laws = [
        ("ptype", LawKind::PType { gain: 0.5 }),
        ("owens_feng", LawKind::OwensFeng { w: 1.0 }),
        ("adaptive_norm", LawKind::Adaptive { w: 1.0, psi: Psi::Norm, f0: InitialF::MinusLambdaMax, f_sign: FSign::Printed, constants }),
        ("adaptive_model", LawKind::Adaptive { w: 1.0, psi: Psi::Model, f0: InitialF::MinusLambdaMax, f_sign: FSign::Printed, constants }),
        ("gradient", LawKind::Gradient { w: 1.0 }),
        // NormOptimal: added once rust/norm_optimal.rs is merged.
    ];
    let p = Plant { operator: &model, free_response: &d };
    let options = TrialOptions { trials: 300, tol: None, record_outputs: false };
    let mut group = c.benchmark_group("trials_300_n5000");
    group.sample_size(20);
    for (name, kind) in laws {
        let law = Law::new(kind, None).unwrap();
        group.bench_function(name, |b| {
            b.iter(|| run_trials(&model, &p, &reference, &law, None, &MeasurementNoise::None, &options).unwrap())
        });
    }
    let law = Law::new(LawKind::OwensFeng { w: 1.0 }, None).unwrap();
    let noise = MeasurementNoise::Gaussian { variance: 0.005, seed: 1, same_every_trial: false };
    group.bench_function("owens_feng_gaussian_noise", |b| {
        b.iter(|| run_trials(&model, &p, &reference, &law, None, &noise, &options).unwrap())
    });
    group.finish();
}

criterion_group!(benches, trials);
criterion_main!(benches);

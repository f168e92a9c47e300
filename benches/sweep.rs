//! One core's sweep throughput, batched (runs in SIMD lanes, [`poilc_rs::batch`]) against one
//! run at a time, in the same process: the README's robustness sweep case — HSSV physical,
//! N = 5000, 300 trials, `AdaptiveWeightPOILC(w = 1)`, perturbations uniform in the eq. 66 box
//! (continuous domain), x0 of Case 1, tol = 10⁻³‖E_0‖ (the adaptive law runs
//! all 300 trials) — 32 runs on one thread, without noise and with Gaussian noise (one seed per
//! row). Run: `cargo bench --profile release --bench sweep`. Before timing, the two tables are
//! checked equal.

use criterion::{criterion_group, criterion_main, Criterion};
use poilc_rs::laws::{Law, LawKind, PlantConstants};
use poilc_rs::lifted::LiftedOperator;
use poilc_rs::noise::MeasurementNoise;
use poilc_rs::spectral::{spectral_bounds, SpectralOptions};
use poilc_rs::sweep::{Perturbation, Sweep, SweepSpec};
use poilc_rs::uncertainty::{random_box, PerturbationDomain};
use poilc_rs::StateSpace;

mod common;

const N: usize = 5000;
const RUNS: usize = 32;

fn sweep(noise: MeasurementNoise, seeds: Vec<u64>) -> Sweep {
    let model = common::hssv(false);
    let op = LiftedOperator::from_plant(&model, N).unwrap();
    let b = spectral_bounds(&op, &SpectralOptions::default()).unwrap();
    let constants = PlantConstants::new(b.s2.estimate, b.lambda_max.estimate, b.lambda_min.estimate).unwrap();
    let reference = common::pitch_rate_command(N);
    let x0 = vec![0.0, 0.1];
    let d = model.free_response(&x0, N).unwrap();
    let e0 = reference.iter().zip(&d).map(|(r, d)| (r - d) * (r - d)).sum::<f64>().sqrt();
    let perturbations = random_box([0.21, 0.13, 0.11], RUNS / seeds.len(), 1)
        .unwrap()
        .into_iter()
        .map(|delta| Perturbation { delta, domain: PerturbationDomain::Continuous { dt: 1e-3 } })
        .collect();
    let (a, b) = common::hssv_continuous(false);
    let spec = SweepSpec {
        model,
        continuous: Some(StateSpace::siso(&a, &b, &[0.0, 1.0], 0.0, None).unwrap()),
        reference,
        x0: Some(x0),
        disturbance: None,
        laws: vec![Law::new(LawKind::adaptive_as_printed(1.0, constants), None).unwrap()],
        perturbations,
        noise,
        seeds,
        trials: 300,
        tol: Some(1e-3 * e0),
        mu: None,
        run_in: 0,
    };
    Sweep::new(spec).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("sweep_adaptive_N={N}_runs={RUNS}_1_thread"));
    group.sample_size(10);
    let gaussian = MeasurementNoise::Gaussian { variance: 1e-6, seed: 0, same_every_trial: false };
    for (name, mut sweep) in
        [("quiet", sweep(MeasurementNoise::None, vec![0])), ("gaussian", sweep(gaussian, vec![1, 2]))]
    {
        let rows = sweep.rows();
        let batched = sweep.run(0..rows, Some(1)).unwrap();
        sweep.set_batching(false);
        let single = sweep.run(0..rows, Some(1)).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&batched.final_error), bits(&single.final_error), "{name}: the batched table differs");
        assert!(batched.errors.is_empty(), "{name}: {:?}", batched.errors);
        assert!(single.updates.iter().all(|&u| u == 300), "{name}: a run stopped early");
        group.bench_function(format!("{name}/per_run"), |b| b.iter(|| sweep.run(0..rows, Some(1)).unwrap()));
        sweep.set_batching(true);
        group.bench_function(format!("{name}/batched"), |b| b.iter(|| sweep.run(0..rows, Some(1)).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

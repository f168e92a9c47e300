//! The learning kernels of `poilc_rs::filters` at N = 5000, beside the plain plant simulation
//! G u they are judged against (issue 15: a trial within 3× a simulation), and the convergence
//! analysis of one plant (issue 15: well under 100 ms at N = 5000). Run:
//! `cargo bench --bench filters`.

use criterion::{criterion_group, criterion_main, Criterion};
use poilc_rs::convergence::lifted_convergence;
use poilc_rs::filters::{Filter, FilterMode, FilteredUpdate, InverseModel};
use poilc_rs::laws::{Law, LawKind, Learning};
use poilc_rs::lifted::{LiftedOperator, LinearOperator};
use poilc_rs::spectral::SpectralOptions;
use poilc_rs::StateSpace;

const N: usize = 5_000;

/// A minimum-phase 4th-order plant, relative degree 2: (z − 0.6)(z + 0.4) over poles 0.95,
/// 0.9 and 0.5 ± 0.3i, in controllable canonical form (the paper's HSSV model is
/// non-minimum-phase, so the inverse refuses it).
fn plant() -> StateSpace {
    let mul = |p: &[f64], q: &[f64]| {
        let mut r = vec![0.0; p.len() + q.len() - 1];
        p.iter().enumerate().for_each(|(i, a)| q.iter().enumerate().for_each(|(j, b)| r[i + j] += a * b));
        r
    };
    let den = mul(&mul(&[1.0, -0.95], &[1.0, -0.9]), &[1.0, -1.0, 0.34]);
    let num = mul(&[1.0, -0.6], &[1.0, 0.4]);
    let n = den.len() - 1;
    let mut a = vec![0.0; n * n];
    (0..n - 1).for_each(|i| a[i * n + i + 1] = 1.0);
    (0..n).for_each(|j| a[(n - 1) * n + j] = -den[n - j]);
    let mut b = vec![0.0; n];
    b[n - 1] = 1.0;
    let c: Vec<f64> = (0..n).map(|j| if j < num.len() { num[num.len() - 1 - j] } else { 0.0 }).collect();
    StateSpace::siso(&a, &b, &c, 0.0, None).unwrap()
}

fn filters(c: &mut Criterion) {
    let plant = plant();
    let u: Vec<f64> = (0..N).map(|i| (i as f64 * 1e-3).sin()).collect();
    let e: Vec<f64> = (0..N).map(|i| (i as f64 * 7e-4).cos()).collect();
    let mut next = vec![0.0; N];
    let low_pass = || Filter::transfer_function("Q", &[0.1, 0.0], &[1.0, -0.9]).unwrap();
    let mut group = c.benchmark_group("filters");
    group.sample_size(30);

    let g = LiftedOperator::from_plant(&plant, N).unwrap();
    group.bench_function("simulation/G u/N=5000", |b| b.iter(|| g.apply(&u, &mut next)));

    let p = FilteredUpdate::p_type(0.5, 1, Some(low_pass()), FilterMode::ZeroPhase, N).unwrap();
    group.bench_function("update/P lead 1, zero-phase Q/N=5000", |b| b.iter(|| p.step(&u, &e, &mut next).unwrap()));

    let pd = FilteredUpdate::pd_type(0.5, 0.2, 1, Some(low_pass()), FilterMode::Lead(0), N).unwrap();
    group.bench_function("update/PD lead 1, causal Q/N=5000", |b| b.iter(|| pd.step(&u, &e, &mut next).unwrap()));

    let l = Filter::transfer_function("L", &[0.3, -0.2, 0.05], &[1.0, -1.2, 0.5]).unwrap();
    let filtered = FilteredUpdate::filtered(l, 3, Some(low_pass()), FilterMode::ZeroPhase, N).unwrap();
    group.bench_function("update/L order 2 lead 3, zero-phase Q/N=5000", |b| {
        b.iter(|| filtered.step(&u, &e, &mut next).unwrap())
    });

    let inverse = InverseModel::from_plant(&plant, N).unwrap();
    group.bench_function("inverse/G⁻¹ e/N=5000", |b| b.iter(|| inverse.apply(&e, &mut next)));
    let realization = plant.lifted_realization().unwrap();
    let inverse_law = FilteredUpdate::inverse_model(&realization, 0.8, None, FilterMode::Lead(0), N).unwrap();
    group
        .bench_function("update/inverse γ G⁻¹/N=5000", |b| b.iter(|| inverse_law.step(&u, &e, &mut next).unwrap()));

    let gradient =
        FilteredUpdate::gradient(LiftedOperator::from_plant(&plant, N).unwrap(), 0.1, None, FilterMode::Lead(0))
            .unwrap();
    group.bench_function("update/gradient β Gᵀ/N=5000", |b| b.iter(|| gradient.step(&u, &e, &mut next).unwrap()));
    group.finish();
}

/// The bracket of ‖Q (I − L G_p)‖₂ at N = 5000 for the plant above and a plant with 10 % more
/// gain and slower poles: the counted route (lead 1, causal Q; 7 states) and the product route
/// (zero-phase Q), and the triangle routes of the gradient law and of norm-optimal ILC (eq. C6/C7).
fn convergence(c: &mut Criterion) {
    let model = plant();
    let true_plant = {
        let (a, b, cm, _) = model.matrices();
        let a: Vec<f64> = (0..4).flat_map(|i| (0..4).map(move |j| (i, j))).map(|(i, j)| a[(i, j)] * 1.01).collect();
        let c: Vec<f64> = cm.iter().map(|v| v * 1.1).collect();
        StateSpace::siso(&a, b.as_slice(), &c, 0.0, None).unwrap()
    };
    let low_pass = || Some(Filter::transfer_function("Q", &[0.1, 0.0], &[1.0, -0.9]).unwrap());
    let law = |learning, q_mode| Law::new(LawKind::Filtered { learning, q: low_pass(), q_mode }, None).unwrap();
    let p_lead = || Learning::Filter { filter: Filter::gain("kp", 0.5).unwrap(), lead: 1 };
    let options = SpectralOptions::default();
    let mut group = c.benchmark_group("convergence");
    group.sample_size(20);
    for (name, law) in [
        ("counted: P lead 1, causal Q", law(p_lead(), FilterMode::Lead(0))),
        ("product: P lead 1, zero-phase Q", law(p_lead(), FilterMode::ZeroPhase)),
        ("triangle: gradient β Gᵀ, causal Q", law(Learning::Gradient { step: 0.1 }, FilterMode::Lead(0))),
        ("triangle: norm-optimal w = 1", Law::new(LawKind::NormOptimal { w: 1.0, input_weight: 0.0 }, None).unwrap()),
    ] {
        group.bench_function(format!("bracket/{name}/N=5000"), |b| {
            b.iter(|| lifted_convergence(&law, &model, &true_plant, N, &options).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, filters, convergence);
criterion_main!(benches);

//! One constrained-ILC trial (issue 16) on the 2-state HSSV model: the sparse state-space QP of
//! `poilc_rs::constrained` with input, rate and output limits that bind, at N = 5000 and 10⁵.
//! `first` builds the update (the structured interior-point method's O(N) work space) and
//! solves; `trial` is a later trial on the built update; `clarabel` (N = 5000 only) is a later
//! trial solved by Clarabel on the sparse KKT system instead, for comparison.
//! Run: `cargo bench --bench constrained -- --warm-up-time 1 --measurement-time 3 --sample-size 10`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use poilc_rs::constrained::{ConstrainedSpec, ConstrainedUpdate, Outcome, Solver};
use poilc_rs::StateSpace;

/// The paper-consistent HSSV model of the notes, discretised by ZOH at 1 ms.
fn hssv() -> StateSpace {
    let a = [0.84546, 1.00776, -195.340, -1.79393];
    let b = [1.69092, 603.777];
    StateSpace::siso_from_continuous(&a, &b, &[0.0, 1.0], 0.0, 1e-3).unwrap()
}

fn constrained(c: &mut Criterion) {
    let plant = hssv();
    let realization = plant.lifted_realization().unwrap();
    let mut group = c.benchmark_group("constrained");
    group.sample_size(10);
    for n in [5_000usize, 100_000] {
        // A pitch-rate reference of ±0.2 rad/s steps; the input limited to ±0.1, its rate to
        // 1e-3 a sample and the output to ±0.25: all three bind on the first trial from u = 0
        // (at N = 5000: 458 active limits).
        let reference: Vec<f64> = (0..n).map(|t| if (t / 1000) % 2 == 0 { 0.2 } else { -0.2 }).collect();
        let u0 = vec![0.0; n];
        let y = plant.simulate(&u0, &[0.0, 0.0]).unwrap();
        let e: Vec<f64> = reference.iter().zip(&y).map(|(r, y)| r - y).collect();
        let mut spec = ConstrainedSpec::new(1.0, 1e-3);
        spec.u_min = Some((-0.1).into());
        spec.u_max = Some(0.1.into());
        spec.du_max = Some(1e-3.into());
        spec.y_min = Some((-0.25).into());
        spec.y_max = Some(0.25.into());
        let solve = |update: &mut ConstrainedUpdate| {
            let mut u = u0.clone();
            match update.update(&mut u, &e, &y).unwrap() {
                Outcome::Solved(step) => step,
                Outcome::Infeasible(why) => panic!("{}", why.message()),
            }
        };
        let mut update = ConstrainedUpdate::new(&realization, n, &spec).unwrap();
        let step = solve(&mut update);
        let (variables, rows) = update.size();
        eprintln!(
            "N = {n}: {variables} variables, {rows} rows, {} iterations by {:?}, max violation {:.1e}",
            step.iterations,
            update.last_solver(),
            step.max_violation
        );
        group.bench_with_input(BenchmarkId::new("first", n), &n, |b, _| {
            b.iter(|| solve(&mut ConstrainedUpdate::new(&realization, n, &spec).unwrap()))
        });
        group.bench_with_input(BenchmarkId::new("trial", n), &n, |b, _| b.iter(|| solve(&mut update)));
        if n <= 5_000 {
            let mut clarabel = ConstrainedUpdate::new(&realization, n, &spec).unwrap().with_solver(Solver::Clarabel);
            solve(&mut clarabel);
            group.bench_with_input(BenchmarkId::new("clarabel", n), &n, |b, _| b.iter(|| solve(&mut clarabel)));
        }
    }
    group.finish();
}

criterion_group!(benches, constrained);
criterion_main!(benches);

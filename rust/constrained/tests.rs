//! The sparse state-space QP against a dense formulation of the same QP (Δ the only variable, G
//! explicit), against the closed form (C2) and norm-optimal ILC when no limit is active, the KKT
//! conditions in Δ, the limits, infeasibility and bad input.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::spec::Expanded;
use super::*;
use crate::lifted::lower_toeplitz;
use crate::norm_optimal::NormOptimalUpdate;
use crate::plant::{random_stable_plant, StateSpace};

fn random_vec(rng: &mut StdRng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| scale * rng.random_range(-1.0..1.0)).collect()
}

fn inf_norm(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

fn relative_difference(x: &[f64], y: &[f64]) -> f64 {
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    inf_norm(&d) / inf_norm(y).max(f64::MIN_POSITIVE)
}

fn dense_g(plant: &StateSpace, dim: usize) -> Mat<f64> {
    lower_toeplitz(&plant.markov_parameters(dim).unwrap()).unwrap()
}

fn mat_vec(g: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..g.nrows()).map(|i| (0..g.ncols()).map(|j| g[(i, j)] * x[j]).sum()).collect()
}

fn mat_t_vec(g: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..g.ncols()).map(|j| (0..g.nrows()).map(|i| g[(i, j)] * x[i]).sum()).collect()
}

/// The Δ of one solved trial (panics on any other outcome, and when the structured method of
/// riccati.rs gave up on a feasible problem unless the update was set to use Clarabel).
fn solved(update: &mut ConstrainedUpdate, u: &[f64], e: &[f64], y: &[f64]) -> (Vec<f64>, SolvedStep) {
    let mut next = u.to_vec();
    let outcome = update.update(&mut next, e, y).unwrap();
    let (answered, gave_up) = update.last_solver().unwrap();
    assert_eq!(gave_up, None, "the structured interior-point method gave up on a feasible problem");
    assert_eq!(answered, update.method);
    match outcome {
        Outcome::Solved(step) => (next.iter().zip(u).map(|(a, b)| a - b).collect(), step),
        Outcome::Infeasible(why) => panic!("unexpectedly infeasible: {}", why.message()),
    }
}

/// (C1) with Δ as the only variable and G dense: P = Gᵀ Q G + R + q I, c = q u − Gᵀ Q e, the
/// limit rows I, −I, the difference matrix and ±G — solved by Clarabel with default-like
/// settings but the same tolerance.
fn dense_reference(g: &Mat<f64>, spec: &Expanded, u: &[f64], e: &[f64], y: &[f64]) -> Vec<f64> {
    let n = spec.dim;
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    for j in 0..n {
        for i in 0..=j {
            let mut v: f64 = (0..n).map(|t| g[(t, i)] * spec.error_weight[t] * g[(t, j)]).sum();
            if i == j {
                v += spec.change_weight[j] + spec.input_weight;
            }
            pi.push(i);
            pj.push(j);
            pv.push(v);
        }
    }
    let qe: Vec<f64> = (0..n).map(|t| spec.error_weight[t] * e[t]).collect();
    let gtqe = mat_t_vec(g, &qe);
    let c: Vec<f64> = (0..n).map(|i| spec.input_weight * u[i] - gtqe[i]).collect();
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    let mut row = 0;
    let mut add = |entries: &[(usize, f64)], rhs: f64, b: &mut Vec<f64>| {
        if rhs.is_finite() {
            for &(j, v) in entries {
                ai.push(row);
                aj.push(j);
                av.push(v);
            }
            b.push(rhs);
            row += 1;
        }
    };
    for t in 0..n {
        add(&[(t, 1.0)], spec.u_max[t] - u[t], &mut b);
        add(&[(t, -1.0)], u[t] - spec.u_min[t], &mut b);
        if t + 1 < n {
            let du = u[t + 1] - u[t];
            add(&[(t + 1, 1.0), (t, -1.0)], spec.du_max[t] - du, &mut b);
            add(&[(t, 1.0), (t + 1, -1.0)], spec.du_max[t] + du, &mut b);
        }
        let g_row: Vec<(usize, f64)> = (0..=t).map(|j| (j, g[(t, j)])).collect();
        let neg_row: Vec<(usize, f64)> = g_row.iter().map(|&(j, v)| (j, -v)).collect();
        add(&g_row, spec.y_max[t] - y[t], &mut b);
        add(&neg_row, y[t] - spec.y_min[t], &mut b);
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let a = CscMatrix::new_from_triplets(b.len(), n, ai, aj, av);
    let cones = [SupportedConeT::NonnegativeConeT(b.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &c, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert!(
        matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        "dense reference: {:?}",
        solver.solution.status
    );
    solver.solution.x.clone()
}

/// The KKT conditions of (C1) in Δ with the multipliers the sparse solve returned: the
/// stationarity residual ‖∇J + Σ λ_i ∇g_i‖∞ relative to ‖∇J‖∞ + ‖Σ λ_i ∇g_i‖∞ + 1, and the
/// largest complementarity product λ_i · slack_i. Returns (stationarity, complementarity).
fn kkt_residuals(
    g: &Mat<f64>,
    spec: &Expanded,
    u: &[f64],
    e: &[f64],
    y: &[f64],
    delta: &[f64],
    step: &SolvedStep,
) -> (f64, f64) {
    let n = spec.dim;
    let gd = mat_vec(g, delta);
    let next: Vec<f64> = (0..n).map(|t| u[t] + delta[t]).collect();
    let predicted: Vec<f64> = (0..n).map(|t| y[t] + gd[t]).collect();
    let weighted: Vec<f64> = (0..n).map(|t| spec.error_weight[t] * (e[t] - gd[t])).collect();
    let gt = mat_t_vec(g, &weighted);
    let grad: Vec<f64> =
        (0..n).map(|t| 2.0 * (-gt[t] + spec.change_weight[t] * delta[t] + spec.input_weight * next[t])).collect();
    let m = &step.multipliers;
    let mut force = vec![0.0; n];
    let mut output_force = vec![0.0; n];
    let mut complementarity = 0.0f64;
    for t in 0..n {
        force[t] += m.get(LimitKind::UMax)[t] - m.get(LimitKind::UMin)[t];
        output_force[t] = m.get(LimitKind::YMax)[t] - m.get(LimitKind::YMin)[t];
        complementarity = complementarity
            .max(m.get(LimitKind::UMax)[t] * (spec.u_max[t] - next[t]).min(1e300))
            .max(m.get(LimitKind::UMin)[t] * (next[t] - spec.u_min[t]).min(1e300))
            .max(m.get(LimitKind::YMax)[t] * (spec.y_max[t] - predicted[t]).min(1e300))
            .max(m.get(LimitKind::YMin)[t] * (predicted[t] - spec.y_min[t]).min(1e300));
        if t + 1 < n {
            let (up, down) = (m.get(LimitKind::DuUp)[t], m.get(LimitKind::DuDown)[t]);
            force[t + 1] += up - down;
            force[t] += down - up;
            let rate = next[t + 1] - next[t];
            complementarity = complementarity
                .max(up * (spec.du_max[t] - rate).min(1e300))
                .max(down * (spec.du_max[t] + rate).min(1e300));
        }
    }
    let gt_force = mat_t_vec(g, &output_force);
    let total: Vec<f64> = (0..n).map(|t| force[t] + gt_force[t]).collect();
    let residual: Vec<f64> = (0..n).map(|t| grad[t] + total[t]).collect();
    for kind in LimitKind::ALL {
        assert!(m.get(kind).iter().all(|v| *v >= 0.0), "{kind:?}: a negative multiplier");
    }
    (inf_norm(&residual) / (inf_norm(&grad) + inf_norm(&total) + 1.0), complementarity)
}

#[test]
fn inactive_limits_give_the_norm_optimal_update() {
    let mut rng = StdRng::seed_from_u64(1601);
    let mut worst = 0.0f64;
    for (order, seed) in [(1usize, 1u64), (2, 2), (3, 3), (4, 4), (6, 5)] {
        for d in [0.0, 0.7] {
            let plant = random_stable_plant(order, seed, d);
            let r = plant.lifted_realization().unwrap();
            for dim in [1usize, 2, 37, 250] {
                for (w, rho) in [(1.0, 0.0), (0.05, 0.01), (0.0, 0.3), (20.0, 0.0)] {
                    let u = random_vec(&mut rng, dim, 1.0);
                    let e = random_vec(&mut rng, dim, 0.5);
                    let y = random_vec(&mut rng, dim, 0.5);
                    let norm_optimal = NormOptimalUpdate::new(&r, dim, w, rho).unwrap();
                    let mut expected = u.clone();
                    norm_optimal.update(&mut expected, &e);
                    let expected: Vec<f64> = expected.iter().zip(&u).map(|(a, b)| a - b).collect();
                    // No limits at all, then finite limits far from the solution (1e3 and 1e6).
                    for far in [None, Some(1e3), Some(1e6)] {
                        let mut spec = ConstrainedSpec::new(1.0, w);
                        spec.input_weight = rho;
                        if let Some(far) = far {
                            spec.u_min = Some((-far).into());
                            spec.u_max = Some(far.into());
                            spec.du_max = Some(far.into());
                            spec.y_min = Some((-far).into());
                            spec.y_max = Some(far.into());
                        }
                        let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
                        let (delta, step) = solved(&mut update, &u, &e, &y);
                        let error = relative_difference(&delta, &expected);
                        let case = format!("n={order} D={d} N={dim} w={w} rho={rho} far={far:?}");
                        assert!(error <= 1e-7, "{case}: {error:e}");
                        assert_eq!(step.max_violation, 0.0, "{case}");
                        for kind in LimitKind::ALL {
                            let largest = inf_norm(step.multipliers.get(kind));
                            assert!(largest <= 1e-6, "{case}: {kind:?} multiplier {largest:e} for an inactive limit");
                        }
                        worst = worst.max(error);
                    }
                }
            }
        }
    }
    eprintln!("inactive limits vs norm-optimal: worst relative difference {worst:.2e}");
}

#[test]
fn per_sample_weights_match_the_closed_form() {
    // (C2) with a run-in window (Q = 0 on the first samples) and per-sample R, solved densely.
    let mut rng = StdRng::seed_from_u64(1602);
    for (order, dim) in [(2usize, 60usize), (3, 200)] {
        let plant = random_stable_plant(order, 40 + order as u64, 0.0);
        let r = plant.lifted_realization().unwrap();
        let g = dense_g(&plant, dim);
        let q_w: Vec<f64> = (0..dim).map(|t| if t < dim / 5 { 0.0 } else { rng.random_range(0.5..2.0) }).collect();
        let r_w: Vec<f64> = (0..dim).map(|_| rng.random_range(0.01..1.0)).collect();
        let input_weight = 0.02;
        let mut spec = ConstrainedSpec::new(q_w.clone(), r_w.clone());
        spec.input_weight = input_weight;
        let u = random_vec(&mut rng, dim, 1.0);
        let e = random_vec(&mut rng, dim, 1.0);
        let y = vec![0.0; dim];
        let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
        let (delta, _) = solved(&mut update, &u, &e, &y);
        let mut m = Mat::<f64>::zeros(dim, dim);
        for i in 0..dim {
            for j in 0..dim {
                m[(i, j)] = (0..dim).map(|t| g[(t, i)] * q_w[t] * g[(t, j)]).sum();
            }
            m[(i, i)] += r_w[i] + input_weight;
        }
        let qe: Vec<f64> = (0..dim).map(|t| q_w[t] * e[t]).collect();
        let gtqe = mat_t_vec(&g, &qe);
        let rhs = Mat::from_fn(dim, 1, |i, _| gtqe[i] - input_weight * u[i]);
        let x = m.llt(Side::Lower).unwrap().solve(&rhs);
        let expected: Vec<f64> = (0..dim).map(|i| x[(i, 0)]).collect();
        let error = relative_difference(&delta, &expected);
        assert!(error <= 1e-7, "n={order} N={dim}: {error:e}");
    }
}

#[test]
fn active_limits_match_the_dense_qp_and_its_kkt_conditions() {
    let mut rng = StdRng::seed_from_u64(1603);
    let mut report = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut binding = 0;
    let mut iterations = 0;
    for case in 0..24usize {
        let order = 1 + case % 4;
        let dim = [5usize, 40, 120, 300][case % 4];
        let plant = random_stable_plant(order, 100 + case as u64, if case % 3 == 0 { 0.5 } else { 0.0 });
        let r = plant.lifted_realization().unwrap();
        let g = dense_g(&plant, dim);
        let u = random_vec(&mut rng, dim, 0.3);
        let y: Vec<f64> = plant.simulate(&u, &vec![0.0; order]).unwrap();
        let reference: Vec<f64> = (0..dim).map(|t| (t as f64 * 0.09).sin() * 2.0).collect();
        let e: Vec<f64> = reference.iter().zip(&y).map(|(a, b)| a - b).collect();
        let mut spec = ConstrainedSpec::new(1.0, [0.01, 0.1, 1.0][case % 3]);
        spec.input_weight = if case % 5 == 0 { 0.01 } else { 0.0 };
        // Limits that bind: inputs within ±0.5 (per sample: wider in the second half), a rate
        // limit, and an output envelope around the reference on some cases.
        let u_max: Vec<f64> = (0..dim).map(|t| if t < dim / 2 { 0.5 } else { 0.8 }).collect();
        spec.u_max = Some(u_max.into());
        spec.u_min = Some((-0.5).into());
        if case % 2 == 0 {
            spec.du_max = Some(0.05.into());
        }
        if case % 3 != 2 {
            let y_max: Vec<f64> = reference.iter().map(|r| r.max(0.0) * 0.6 + 0.05).collect();
            spec.y_max = Some(y_max.into());
            spec.y_min = Some(Limit::Constant(-1.0));
        }
        let expanded = spec.expand(dim, 1, 1).unwrap();
        // The previous input may violate the new limits: the QP must still bring it inside.
        let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
        let (delta, step) = solved(&mut update, &u, &e, &y);
        let mut clarabel = ConstrainedUpdate::new(&r, dim, &spec).unwrap().with_solver(Solver::Clarabel);
        let (sparse, _) = solved(&mut clarabel, &u, &e, &y);
        let dense = dense_reference(&g, &expanded, &u, &e, &y);
        let error = relative_difference(&delta, &dense).max(relative_difference(&delta, &sparse));
        iterations = iterations.max(step.iterations);
        let (stationarity, complementarity) = kkt_residuals(&g, &expanded, &u, &e, &y, &delta, &step);
        let active: usize =
            LimitKind::ALL.iter().map(|k| step.multipliers.get(*k).iter().filter(|v| **v > 1e-6).count()).sum();
        let label = format!("case {case}: n={order} N={dim}, {active} active limits");
        binding += usize::from(active > 0);
        assert!(
            error <= 1e-6,
            "{label}: vs dense and Clarabel {error:e} (vs dense {:e})",
            relative_difference(&delta, &dense)
        );
        assert!(step.max_violation <= 1e-9, "{label}: violation {:e}", step.max_violation);
        assert!(stationarity <= 1e-8, "{label}: stationarity {stationarity:e}");
        assert!(complementarity <= 1e-8, "{label}: complementarity {complementarity:e}");
        report = (
            report.0.max(error),
            report.1.max(step.max_violation),
            report.2.max(stationarity),
            report.3.max(complementarity),
        );
    }
    assert!(binding >= 20, "the limits were meant to bind in most cases, bound in {binding} of 24");
    eprintln!(
        "active limits ({binding} of 24 cases binding): worst vs dense and Clarabel {:.2e}, violation {:.2e}, \
         stationarity {:.2e}, complementarity {:.2e}, at most {iterations} iterations",
        report.0, report.1, report.2, report.3
    );
}

#[test]
fn every_limit_kind_binds_and_the_structured_method_matches_clarabel_and_the_dense_qp() {
    // From u_j = 0 with a zero free response (Δ = 0 is feasible): a reference beyond the output
    // envelope on both sides, input and rate limits both ways, per-sample weights with a run-in
    // window (Q = 0) and q > 0 on some cases.
    let mut rng = StdRng::seed_from_u64(1604);
    let mut kinds_binding = [0usize; 6];
    let (mut worst, mut iterations) = (0.0f64, 0u32);
    for case in 0..12usize {
        let order = 1 + case % 4;
        let dim = [30usize, 100, 300][case % 3];
        let plant = random_stable_plant(order, 300 + case as u64, if case % 4 == 1 { 0.4 } else { 0.0 });
        let r = plant.lifted_realization().unwrap();
        let g = dense_g(&plant, dim);
        let gain = mat_vec(&g, &vec![1.0; dim]).iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-3);
        let reference: Vec<f64> = (0..dim).map(|t| if (t / 25) % 2 == 0 { 1.5 } else { -1.5 }).collect();
        let u = vec![0.0; dim];
        let y = vec![0.0; dim];
        let q_w: Vec<f64> = (0..dim).map(|t| if t < 5 { 0.0 } else { rng.random_range(0.5..2.0) }).collect();
        let r_w: Vec<f64> = (0..dim).map(|_| rng.random_range(0.01..0.2)).collect();
        let mut spec = ConstrainedSpec::new(q_w, r_w);
        spec.input_weight = if case % 3 == 1 { 0.02 } else { 0.0 };
        // The input may reach about 1.2 / gain in steady state, the output ±1.
        let u_limit = 1.3 / gain;
        spec.u_max = Some(u_limit.into());
        spec.u_min = Some((-u_limit).into());
        spec.du_max = Some((u_limit / 8.0).into());
        spec.y_max = Some(1.0.into());
        spec.y_min = Some(Limit::PerSample((0..dim).map(|t| if t < dim / 2 { -1.0 } else { -0.9 }).collect()));
        let expanded = spec.expand(dim, 1, 1).unwrap();
        let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
        let (delta, step) = solved(&mut update, &u, &reference, &y);
        let mut clarabel = ConstrainedUpdate::new(&r, dim, &spec).unwrap().with_solver(Solver::Clarabel);
        let (sparse, _) = solved(&mut clarabel, &u, &reference, &y);
        let dense = dense_reference(&g, &expanded, &u, &reference, &y);
        let label = format!("case {case}: n={order} N={dim}");
        let error = relative_difference(&delta, &dense).max(relative_difference(&delta, &sparse));
        assert!(error <= 1e-6, "{label}: vs dense and Clarabel {error:e}");
        assert!(step.max_violation <= 1e-9, "{label}: violation {:e}", step.max_violation);
        let (stationarity, complementarity) = kkt_residuals(&g, &expanded, &u, &reference, &y, &delta, &step);
        assert!(stationarity <= 1e-8, "{label}: stationarity {stationarity:e}");
        assert!(complementarity <= 1e-8, "{label}: complementarity {complementarity:e}");
        for (k, kind) in LimitKind::ALL.iter().enumerate() {
            kinds_binding[k] += usize::from(step.multipliers.get(*kind).iter().any(|v| *v > 1e-6));
        }
        worst = worst.max(error);
        iterations = iterations.max(step.iterations);
    }
    assert!(kinds_binding.iter().all(|&c| c >= 2), "every limit kind must bind in some cases: {kinds_binding:?}");
    eprintln!(
        "every limit kind ({kinds_binding:?} cases binding): worst vs dense and Clarabel {worst:.2e}, at most \
         {iterations} iterations"
    );
}

#[test]
fn the_polish_reaches_the_dense_qp_on_small_problems_with_a_run_in_window() {
    // The problems on which the interior-point answer alone missed the dense QP by ~1e−6
    // (tests/test_constrained_law.py found one: n = 1, N = 5, R = 0.1, Q = 0 on the first
    // sample): short horizons, an unweighted run-in, small change weights, every limit kind.
    let mut rng = StdRng::seed_from_u64(1616);
    let (mut worst, mut polished, mut cases) = (0.0f64, 0usize, 0usize);
    for case in 0..60usize {
        let order = 1 + case % 3;
        let dim = 3 + (case * 7) % 38;
        let plant = random_stable_plant(order, 900 + case as u64, 0.0);
        let r = plant.lifted_realization().unwrap();
        let g = dense_g(&plant, dim);
        let gain = mat_vec(&g, &vec![1.0; dim]).iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-3);
        let reference: Vec<f64> = (0..dim).map(|t| 0.5 * (6.0 * t as f64 / dim as f64).sin()).collect();
        let (u, y) = (vec![0.0; dim], vec![0.0; dim]);
        let q_w: Vec<f64> = (0..dim).map(|t| if t < dim / 5 { 0.0 } else { 1.0 }).collect();
        let mut spec = ConstrainedSpec::new(q_w, if case % 2 == 0 { 0.1 } else { 1.0 });
        spec.input_weight = if case % 3 == 2 { 0.05 } else { 0.0 };
        let u_limit = 0.4 / gain;
        if case % 4 != 3 {
            spec.u_max = Some(Limit::PerSample((0..dim).map(|_| u_limit * rng.random_range(0.8..1.2)).collect()));
            spec.u_min = Some((-u_limit).into());
        }
        if case % 4 != 1 {
            spec.du_max = Some((u_limit / 3.0).into());
        }
        if case % 4 != 2 {
            spec.y_max = Some(0.3.into());
            spec.y_min = Some((-0.4).into());
        }
        let expanded = spec.expand(dim, 1, 1).unwrap();
        let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
        let (delta, step) = solved(&mut update, &u, &reference, &y);
        let dense = dense_reference(&g, &expanded, &u, &reference, &y);
        let error = relative_difference(&delta, &dense);
        assert!(error <= 1e-8, "case {case}: n={order} N={dim}: vs dense {error:e} (polished {})", step.polished);
        assert!(step.max_violation <= 1e-9, "case {case}: violation {:e}", step.max_violation);
        let (stationarity, complementarity) = kkt_residuals(&g, &expanded, &u, &reference, &y, &delta, &step);
        assert!(
            stationarity <= 1e-10 && complementarity <= 1e-12,
            "case {case}: KKT {stationarity:e} {complementarity:e}"
        );
        worst = worst.max(error);
        polished += usize::from(step.polished);
        cases += 1;
    }
    // The polish is kept on nearly every problem (a wrong active-set guess keeps the
    // interior-point answer, which the tolerances above must then also meet).
    assert!(polished * 10 >= cases * 9, "polished {polished} of {cases}");
    eprintln!("polish: {polished} of {cases} kept, worst vs dense {worst:.2e}");
}

#[test]
fn reusing_the_solver_over_trials_changes_nothing_and_the_error_never_grows() {
    // Noise-free ILC with q = 0 and u_j feasible: J(Δ) ≤ J(0) = ‖e_j‖²_Q, so ‖e_{j+1}‖_Q ≤ ‖e_j‖_Q.
    let plant = random_stable_plant(2, 7, 0.0);
    let r = plant.lifted_realization().unwrap();
    let dim = 400;
    let reference: Vec<f64> = (0..dim).map(|t| (t as f64 * 0.03).sin()).collect();
    let mut spec = ConstrainedSpec::new(1.0, 0.1);
    spec.u_min = Some((-0.6).into());
    spec.u_max = Some(0.6.into());
    spec.du_max = Some(0.04.into());
    spec.y_max = Some(0.8.into());
    let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
    let mut u = vec![0.0; dim];
    let mut previous = f64::INFINITY;
    for trial in 0..12 {
        let y = plant.simulate(&u, &[0.0, 0.0]).unwrap();
        let e: Vec<f64> = reference.iter().zip(&y).map(|(a, b)| a - b).collect();
        let norm = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(norm <= previous * (1.0 + 1e-9), "trial {trial}: ‖e‖ grew from {previous} to {norm}");
        previous = norm;
        let mut fresh = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
        let (fresh_delta, _) = solved(&mut fresh, &u, &e, &y);
        let (delta, step) = solved(&mut update, &u, &e, &y);
        assert!(relative_difference(&delta, &fresh_delta) <= 1e-7, "trial {trial}");
        assert!(step.max_violation <= 1e-9, "trial {trial}: violation {:e}", step.max_violation);
        u.iter_mut().zip(&delta).for_each(|(a, d)| *a += d);
        let y_next = plant.simulate(&u, &[0.0, 0.0]).unwrap();
        assert!(y_next.iter().all(|v| *v <= 0.8 + 1e-9), "trial {trial}: the output limit is exceeded");
    }
}

#[test]
fn infeasible_limits_are_reported_and_the_input_kept() {
    // y(t+1) = 0.5 y(t) + u(t): ŷ(0) = u(0) ≤ u_max = 1 cannot reach y_min = 3.
    let plant = StateSpace::siso(&[0.5], &[1.0], &[1.0], 0.0, None).unwrap();
    let r = plant.lifted_realization().unwrap();
    let dim = 50;
    let mut spec = ConstrainedSpec::new(1.0, 0.1);
    spec.u_min = Some((-1.0).into());
    spec.u_max = Some(1.0.into());
    let y_min: Vec<f64> = (0..dim).map(|t| if t < 3 { 3.0 } else { f64::NEG_INFINITY }).collect();
    spec.y_min = Some(y_min.into());
    let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
    let u0 = vec![0.2; dim];
    let mut u = u0.clone();
    let y = plant.simulate(&u, &[0.0]).unwrap();
    let e = vec![1.0; dim];
    let why = match update.update(&mut u, &e, &y).unwrap() {
        Outcome::Infeasible(why) => why,
        Outcome::Solved(step) => panic!("solved an infeasible problem: {step:?}"),
    };
    assert_eq!(u, u0, "the input must be left unchanged");
    let (answered, gave_up) = update.last_solver().unwrap();
    assert_eq!(answered, Solver::Clarabel, "only Clarabel certifies infeasibility");
    assert!(gave_up.is_some(), "the structured method must have given up first");
    eprintln!("infeasible: the structured method gave up by {gave_up:?}");
    let kinds: Vec<LimitKind> = why.involved.iter().map(|l| l.kind).collect();
    assert!(kinds.contains(&LimitKind::YMin) && kinds.contains(&LimitKind::UMax), "{kinds:?}");
    let y_min = why.involved.iter().find(|l| l.kind == LimitKind::YMin).unwrap();
    assert_eq!(y_min.first, 0, "{why:?}");
    let message = why.message();
    assert!(message.contains("y_min") && message.contains("u_max") && message.contains("unchanged"), "{message}");
    eprintln!("{message}");

    // A rate limit that cannot climb to an output floor in time is infeasible too.
    let mut spec = ConstrainedSpec::new(1.0, 0.1);
    spec.du_max = Some(0.01.into());
    let y_min: Vec<f64> = (0..dim).map(|t| if t == 4 { 2.0 } else { f64::NEG_INFINITY }).collect();
    spec.y_min = Some(y_min.into());
    spec.u_max = Some(0.0.into());
    let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
    let mut u = vec![0.0; dim];
    assert!(matches!(update.update(&mut u, &e, &vec![0.0; dim]).unwrap(), Outcome::Infeasible(_)));
    assert_eq!(u, vec![0.0; dim]);
}

#[test]
fn bad_arguments_are_named() {
    let r = random_stable_plant(2, 3, 0.0).lifted_realization().unwrap();
    let name = |spec: ConstrainedSpec, dim: usize| match ConstrainedUpdate::new(&r, dim, &spec) {
        Err(Error::Argument { argument, .. }) => argument,
        other => panic!("expected an argument error, got {other:?}"),
    };
    let base = ConstrainedSpec::new(1.0, 0.1);
    let with = |f: &dyn Fn(&mut ConstrainedSpec)| {
        let mut s = base.clone();
        f(&mut s);
        s
    };
    assert_eq!(name(base.clone(), 0), "n");
    assert_eq!(name(with(&|s| s.error_weight = (-1.0).into()), 10), "Q");
    assert_eq!(name(with(&|s| s.error_weight = vec![1.0; 9].into()), 10), "Q");
    assert_eq!(name(with(&|s| s.change_weight = f64::NAN.into()), 10), "R");
    assert_eq!(name(with(&|s| s.change_weight = 0.0.into()), 10), "R");
    assert_eq!(name(with(&|s| s.input_weight = -0.1), 10), "input_weight");
    assert_eq!(
        name(
            with(&|s| {
                s.u_min = Some(1.0.into());
                s.u_max = Some(0.5.into())
            }),
            10
        ),
        "u_min"
    );
    assert_eq!(name(with(&|s| s.u_max = Some(f64::NEG_INFINITY.into())), 10), "u_max");
    assert_eq!(name(with(&|s| s.u_min = Some(f64::INFINITY.into())), 10), "u_min");
    assert_eq!(name(with(&|s| s.du_max = Some((-0.1).into())), 10), "du_max");
    assert_eq!(name(with(&|s| s.du_max = Some(vec![1.0; 10].into())), 10), "du_max");
    assert_eq!(name(with(&|s| s.y_max = Some(vec![1.0; 11].into())), 10), "y_max");
    assert_eq!(name(with(&|s| s.y_min = Some(f64::NAN.into())), 10), "y_min");
    // R = 0 is fine with q > 0.
    let ok = with(&|s| {
        s.change_weight = 0.0.into();
        s.input_weight = 0.1
    });
    assert!(ConstrainedUpdate::new(&r, 10, &ok).is_ok());
    let mut update = ConstrainedUpdate::new(&r, 10, &base).unwrap();
    let arg = |res: Result<Outcome>| match res {
        Err(Error::Argument { argument, .. }) => argument,
        other => panic!("expected an argument error, got {other:?}"),
    };
    assert_eq!(arg(update.update(&mut [0.0; 9], &[0.0; 10], &[0.0; 10])), "u");
    assert_eq!(arg(update.update(&mut [0.0; 10], &[f64::NAN; 10], &[0.0; 10])), "e");
    assert_eq!(arg(update.update(&mut [0.0; 10], &[0.0; 10], &[0.0; 11])), "y");
}

/// A random symmetric positive definite k×k matrix (row-major), LLᵀ + 0.2 I.
fn random_spd(rng: &mut StdRng, k: usize) -> Vec<f64> {
    let l = random_vec(rng, k * k, 1.0);
    let mut out = vec![0.0; k * k];
    for i in 0..k {
        for j in 0..k {
            out[i * k + j] = (0..k).map(|s| l[i * k + s] * l[j * k + s]).sum::<f64>() + if i == j { 0.2 } else { 0.0 };
        }
    }
    out
}

/// One MIMO trial by Clarabel (the only method for several channels): Δ and the step.
fn solved_mimo(update: &mut ConstrainedUpdate, u: &[f64], e: &[f64], y: &[f64]) -> (Vec<f64>, SolvedStep) {
    let mut next = u.to_vec();
    let outcome = update.update(&mut next, e, y).unwrap();
    assert_eq!(update.last_solver(), Some((Solver::Clarabel, None)), "MIMO trials go to Clarabel");
    match outcome {
        Outcome::Solved(step) => (next.iter().zip(u).map(|(a, b)| a - b).collect(), step),
        Outcome::Infeasible(why) => panic!("unexpectedly infeasible: {}", why.message()),
    }
}

#[test]
fn mimo_inactive_limits_equal_weighted_norm_optimal() {
    use crate::norm_optimal::{NormOptimalWeights, Weight};
    use crate::plant::random_stable_mimo;
    let mut rng = StdRng::seed_from_u64(1610);
    let mut worst = 0.0f64;
    for (seed, (m, p)) in [(1usize, 2usize), (2, 1), (2, 2), (3, 2)].into_iter().enumerate() {
        for feedthrough in [false, true] {
            let plant = random_stable_mimo(3, m, p, 70 + seed as u64, feedthrough);
            let r = plant.lifted_realization().unwrap();
            let dim = 40;
            let per_sample_q: Vec<f64> = (0..dim).flat_map(|_| random_spd(&mut rng, p)).collect();
            for (q, rw, rho) in [
                (Weight::Matrix { size: p, values: random_spd(&mut rng, p) }, Weight::Scalar(0.3), 0.0),
                (Weight::MatrixPerSample { size: p, values: per_sample_q.clone() }, Weight::Scalar(0.0), 0.2),
                (Weight::Scalar(1.0), Weight::Matrix { size: m, values: random_spd(&mut rng, m) }, 0.05),
            ] {
                let weights = NormOptimalWeights { q: q.clone(), r: rw.clone(), input_weight: rho };
                let norm_optimal = NormOptimalUpdate::with_weights(&r, dim, &weights).unwrap();
                let u = random_vec(&mut rng, dim * m, 1.0);
                let e = random_vec(&mut rng, dim * p, 0.5);
                let y = random_vec(&mut rng, dim * p, 0.5);
                let mut expected = u.clone();
                norm_optimal.update(&mut expected, &e);
                let expected: Vec<f64> = expected.iter().zip(&u).map(|(a, b)| a - b).collect();
                let mut spec = ConstrainedSpec::new(q, rw);
                spec.input_weight = rho;
                spec.u_min = Some((-1e3).into());
                spec.u_max = Some(1e3.into());
                spec.du_max = Some(1e3.into());
                spec.y_max = Some(1e3.into());
                let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap().with_solver(Solver::Riccati);
                let (delta, step) = solved_mimo(&mut update, &u, &e, &y);
                let error = relative_difference(&delta, &expected);
                assert!(error <= 1e-7, "m={m} p={p} D={feedthrough}: {error:e}");
                assert_eq!(step.max_violation, 0.0);
                worst = worst.max(error);
            }
        }
    }
    eprintln!("MIMO inactive limits vs weighted norm-optimal: worst relative difference {worst:.2e}");
}

#[test]
fn mimo_limits_hold_per_channel_and_bind() {
    // A fixed 2×2 plant and data on which every kind given binds on some channel (checked
    // below: a wrong row would otherwise go unseen).
    let (m, p, dim) = (2usize, 2usize, 60usize);
    let a = [0.8, 0.1, -0.1, 0.7];
    let plant = StateSpace::new(&a, &[1.0, 0.2, 0.0, 1.0], &[1.0, 0.0, 0.3, 1.0], &[0.0; 4], m, None).unwrap();
    let r = plant.lifted_realization().unwrap();
    let (u_max, du_max) = ([0.1, 0.5], [0.05, 0.1]);
    let u_min = |i: usize| -0.2 - 0.1 * (i % m) as f64;
    let y_max = |i: usize| if i % p == 0 { 10.0 } else { 0.1 };
    let mut spec = ConstrainedSpec::new(1.0, 0.05);
    // Per channel (m values), per sample and channel (tables), and a rate limit per input.
    spec.u_max = Some(Limit::PerSample(u_max.to_vec()));
    spec.u_min = Some(Limit::Table { channels: m, values: (0..dim * m).map(u_min).collect() });
    spec.du_max = Some(Limit::PerSample(du_max.to_vec()));
    spec.y_max = Some(Limit::Table { channels: p, values: (0..dim * p).map(y_max).collect() });
    let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
    let u = vec![0.0; dim * m];
    let e: Vec<f64> = (0..dim * p)
        .map(|i| 2.0 * (2.0 * std::f64::consts::PI * (i / p) as f64 / 15.0 + (i % p) as f64).sin())
        .collect();
    let y = vec![0.0; dim * p];
    let (delta, step) = solved_mimo(&mut update, &u, &e, &y);
    assert!(step.max_violation <= 1e-9, "{:e}", step.max_violation);
    let mut gd = vec![0.0; dim * p];
    r.apply(&delta, &mut gd);
    for t in 0..dim {
        for i in 0..m {
            let v = delta[t * m + i];
            assert!(v <= u_max[i] + 1e-9 && v >= u_min(t * m + i) - 1e-9, "u({t}, {i}) = {v}");
            if t + 1 < dim {
                assert!((delta[(t + 1) * m + i] - v).abs() <= du_max[i] + 1e-9);
            }
        }
        for k in 0..p {
            assert!(gd[t * p + k] <= y_max(t * p + k) + 1e-9);
        }
    }
    for kind in [LimitKind::UMax, LimitKind::UMin, LimitKind::DuUp, LimitKind::DuDown, LimitKind::YMax] {
        assert!(inf_norm(step.multipliers.get(kind)) > 1e-6, "{kind:?} never binds");
    }
    assert_eq!(step.multipliers.get(LimitKind::UMax).len(), dim * m);
    assert_eq!(step.multipliers.get(LimitKind::DuUp).len(), (dim - 1) * m);
    // J of (C1) at the answer is below J at another feasible point (half the step: the limits
    // are convex and hold at 0).
    let half: Vec<f64> = delta.iter().map(|d| 0.5 * d).collect();
    let mut g_half = vec![0.0; dim * p];
    r.apply(&half, &mut g_half);
    let expanded = spec.expand(dim, m, p).unwrap();
    assert!(step.cost < expanded.cost(&u, &half, &e, &g_half));
}

#[test]
fn mimo_infeasibility_names_the_channel_and_sample() {
    use crate::plant::random_stable_mimo;
    let (m, p, dim) = (2usize, 2usize, 20usize);
    let plant = random_stable_mimo(2, m, p, 82, false);
    let r = plant.lifted_realization().unwrap();
    let mut spec = ConstrainedSpec::new(1.0, 0.1);
    spec.u_min = Some((-0.1).into());
    spec.u_max = Some(0.1.into());
    let mut y_min = vec![f64::NEG_INFINITY; dim * p];
    y_min[5 * p + 1] = 100.0;
    spec.y_min = Some(Limit::Table { channels: p, values: y_min });
    let mut update = ConstrainedUpdate::new(&r, dim, &spec).unwrap();
    let mut u = vec![0.05; dim * m];
    let before = u.clone();
    let why = match update.update(&mut u, &vec![1.0; dim * p], &vec![0.0; dim * p]).unwrap() {
        Outcome::Infeasible(why) => why,
        other => panic!("expected infeasible, got {other:?}"),
    };
    assert_eq!(u, before);
    let message = why.message();
    assert!(message.contains("y_min of output 1 at sample 5"), "{message}");
    assert!(why.involved.iter().all(|l| l.channel.is_some()));
}

#[test]
fn mimo_bad_weights_and_limits_are_named() {
    use crate::norm_optimal::Weight;
    use crate::plant::random_stable_mimo;
    let plant = random_stable_mimo(2, 2, 2, 83, false);
    let r = plant.lifted_realization().unwrap();
    let dim = 10;
    let message = |f: &dyn Fn(&mut ConstrainedSpec)| {
        let mut spec = ConstrainedSpec::new(1.0, 0.1);
        f(&mut spec);
        match ConstrainedUpdate::new(&r, dim, &spec) {
            Err(Error::Argument { argument, message }) => format!("{argument}: {message}"),
            other => panic!("expected an argument error, got {other:?}"),
        }
    };
    fn matrix(size: usize, values: Vec<f64>) -> QpWeight {
        QpWeight::Weight(Weight::Matrix { size, values })
    }
    let check = |got: String, expected: &str| assert!(got.starts_with(expected), "expected {expected:?}, got {got:?}");
    let eye3 = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    check(message(&|s| s.error_weight = matrix(3, eye3.clone())), "Q: is a 3×3");
    check(message(&|s| s.change_weight = matrix(2, vec![1.0, 0.5, 0.0, 1.0])), "R: must be symmetric");
    check(message(&|s| s.error_weight = matrix(2, vec![1.0, 0.0, 0.0, -1.0])), "Q: must be positive semidefinite");
    check(message(&|s| s.change_weight = matrix(2, vec![1.0; 4])), "R: R + input_weight·I is not positive");
    check(message(&|s| s.change_weight = matrix(2, vec![1.0, f64::NAN, f64::NAN, 1.0])), "R:");
    check(
        message(&|s| s.error_weight = QpWeight::PerChannel { channels: 2, values: vec![-1.0; 20] }),
        "Q: entry (0, 0)",
    );
    check(
        message(&|s| s.error_weight = QpWeight::PerChannel { channels: 3, values: vec![1.0; 30] }),
        "Q: has 3 columns",
    );
    check(
        message(&|s| s.u_max = Some(Limit::PerSample(vec![1.0; 3]))),
        "u_max: has 3 entries, expected one per channel",
    );
    check(message(&|s| s.du_max = Some(Limit::Table { channels: 3, values: vec![1.0; 27] })), "du_max: has 3 columns");
    check(message(&|s| s.du_max = Some(Limit::Table { channels: 2, values: vec![1.0; 20] })), "du_max: has 10 rows");
    check(
        message(&|s| s.y_min = Some(Limit::Table { channels: 2, values: vec![f64::NAN; 20] })),
        "y_min: entry (0, 0)",
    );
    check(message(&|s| s.du_max = Some(Limit::PerSample(vec![0.1, -0.1]))), "du_max: entry (0, 1) is -0.1");
    check(
        message(&|s| {
            s.u_min = Some(Limit::PerSample(vec![0.0, 1.0]));
            s.u_max = Some(0.5.into());
        }),
        "u_min: u_min[0, 1] = 1 exceeds u_max[0, 1]",
    );
}

#[test]
fn specs_are_checked_without_a_plant_in_every_reading() {
    use crate::norm_optimal::Weight;
    // Per-channel limits of a two-input plant (1-D of length m): a valid reading exists.
    let mut spec = ConstrainedSpec::new(1.0, 0.1);
    spec.u_max = Some(Limit::PerSample(vec![1.0, 2.0]));
    spec.du_max = Some(Limit::PerSample(vec![0.5, 0.5]));
    spec.check_without_plant().unwrap();
    let mut mimo = ConstrainedSpec::new(Weight::Matrix { size: 2, values: vec![1.0, 0.2, 0.2, 1.0] }, 0.1);
    mimo.y_max = Some(Limit::PerSample(vec![1.0, 2.0]));
    mimo.check_without_plant().unwrap();
    // No reading passes: the single-channel reading's error.
    let mut bad = ConstrainedSpec::new(1.0, 0.1);
    bad.u_min = Some(Limit::PerSample(vec![0.0, 3.0]));
    bad.u_max = Some(Limit::PerSample(vec![1.0, 2.0]));
    match bad.check_without_plant() {
        Err(Error::Argument { argument, message }) => {
            assert_eq!(argument, "u_min");
            assert!(message.starts_with("u_min[1] = 3"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    mimo.error_weight = QpWeight::Weight(Weight::Matrix { size: 2, values: vec![1.0, 0.0, 0.0, -1.0] });
    assert!(mimo.check_without_plant().is_err());
}

//! Measurement noise Q_j added to the output of trial j (eq. 61, §4.2), in the three situations
//! of the paper:
//!
//! 1. the same Q in every trial: [`MeasurementNoise::Fixed`], or
//!    [`MeasurementNoise::Gaussian`] with `same_every_trial` (one draw, trial index 0);
//! 2. a deterministic signal that differs between trials: [`MeasurementNoise::PerTrial`] (a
//!    given (trials+1)×N array) or [`MeasurementNoise::Sinusoid`],
//!    `Q_j(i) = a sin(2π f i + φ₀ + j Δφ)` with f in cycles per sample;
//! 3. seeded Gaussian noise [`MeasurementNoise::Gaussian`], drawn by a counter-based generator so
//!    that the NumPy reference can reproduce it without storing trials×N numbers:
//!
//! ```text
//! h(x)   = SplitMix64 output for state x:  z = x + 0x9E3779B97F4A7C15;
//!          z = (z ^ z>>30) · 0xBF58476D1CE4E5B9;  z = (z ^ z>>27) · 0x94D049BB133111EB;  z ^ z>>31
//!          (all arithmetic wrapping mod 2⁶⁴)
//! k_j    = h(h(seed) ^ j)                       (j the trial index; 0 when same_every_trial)
//! a, b   = h(k_j ^ 2i), h(k_j ^ (2i+1))         (i the sample index)
//! u₁     = ((a >> 11) + 1) · 2⁻⁵³ ∈ (0, 1],   u₂ = (b >> 11) · 2⁻⁵³ ∈ [0, 1)
//! Q_j(i) = σ √(−2 ln u₁) cos(2π u₂)             (Box–Muller, σ² the variance)
//! ```
//!
//! # The experiments of model-free laws
//!
//! A model-free update (eqs. M1–M5 of [`crate::filters::model_free`]) runs experiments on the
//! plant between trial j and trial j + 1: e = 1 the adjoint experiment, e = 2 the step
//! experiment. Each gets its own Gaussian draw, keyed off the trial's key,
//!
//! ```text
//! k_{j,e} = h(k_j ^ e),   e = 1 (adjoint), 2 (step)                                       (N1)
//! ```
//!
//! with a, b, u₁, u₂ and Q as above (k_{j,e} for k_j). The trial's own draw k_j is unchanged,
//! so the trials of a model-free run see the same noise as those of any other law with the same
//! seed, and the draws depend on (seed, j, e, i) only, never on a thread count.
//! [`MeasurementNoise::for_experiment`] gives `None` for the noises that repeat every run (none,
//! fixed, Gaussian with `same_every_trial`, a sinusoid with `phase_step = 0`), which cancel in
//! the experiments' differences; a per-trial table or a sinusoid that moves between trials has
//! no value for an experiment and is refused there.
//!
//! # Several output channels
//!
//! The output of a plant with p outputs is stacked time-major (entry i = t·p + r for sample t,
//! channel r), and the noise is indexed by that flat entry i: a [`MeasurementNoise::Fixed`]
//! vector is an (N, p) array flattened, a [`MeasurementNoise::PerTrial`] row likewise, and the
//! Gaussian draw above uses the flat i. [`MeasurementNoise::GaussianChannels`] gives each channel
//! its own variance, σ = σ_(i mod p): the same standard normal numbers, scaled per channel (for
//! p = 1 it is [`MeasurementNoise::Gaussian`] exactly).

use crate::error::{ensure_finite, Error, Result};

/// SplitMix64 output for state `x` (see the module documentation).
#[inline]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The standard normal sample (seed, trial, sample) of the module documentation.
#[inline]
fn gaussian(key: u64, sample: u64) -> f64 {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let a = splitmix64(key ^ sample.wrapping_mul(2));
    let b = splitmix64(key ^ sample.wrapping_mul(2).wrapping_add(1));
    let u1 = ((a >> 11) + 1) as f64 * SCALE;
    let u2 = (b >> 11) as f64 * SCALE;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The noise of one trial, sample by sample ([`MeasurementNoise::for_trial`]).
#[derive(Debug, Clone, Copy)]
pub enum TrialNoise<'a> {
    None,
    Table(&'a [f64]),
    Sinusoid {
        amplitude: f64,
        omega: f64,
        offset: f64,
    },
    Gaussian {
        sigma: f64,
        key: u64,
    },
    /// σ_r² = `variances[r]` for flat entry i of channel r = i mod p.
    GaussianChannels {
        variances: &'a [f64],
        key: u64,
    },
}

impl TrialNoise<'_> {
    /// `y + Q_trial(i)` (y itself when there is no noise).
    #[inline(always)]
    pub fn add(&self, i: usize, y: f64) -> f64 {
        match *self {
            TrialNoise::None => y,
            TrialNoise::Table(q) => y + q[i],
            TrialNoise::Sinusoid { amplitude, omega, offset } => y + amplitude * (omega * i as f64 + offset).sin(),
            TrialNoise::Gaussian { sigma, key } => y + sigma * gaussian(key, i as u64),
            TrialNoise::GaussianChannels { variances, key } => {
                y + variances[i % variances.len()].sqrt() * gaussian(key, i as u64)
            }
        }
    }
}

/// Measurement noise of §4.2.
#[derive(Debug, Clone, PartialEq)]
pub enum MeasurementNoise {
    /// No noise.
    None,
    /// Situation 1: the same vector Q (length N) every trial.
    Fixed(Vec<f64>),
    /// Situation 2: row j (length N) of a row-major `rows`×N array is Q_j; needs rows ≥ trials+1.
    PerTrial { values: Vec<f64>, rows: usize },
    /// Situation 2: Q_j(i) = amplitude · sin(2π frequency i + phase + j phase_step).
    Sinusoid { amplitude: f64, frequency: f64, phase: f64, phase_step: f64 },
    /// Situation 3 (or 1 with `same_every_trial`): Gaussian of the given variance, seeded.
    Gaussian { variance: f64, seed: u64, same_every_trial: bool },
    /// [`MeasurementNoise::Gaussian`] with one variance per output channel (p values).
    GaussianChannels { variances: Vec<f64>, seed: u64, same_every_trial: bool },
}

impl MeasurementNoise {
    /// Checks the values a noise has on its own, before N and the number of trials are known:
    /// every entry finite and a variance ≥ 0. [`Self::validate`] checks them again with the
    /// shapes.
    pub fn check_values(&self) -> Result<()> {
        match self {
            MeasurementNoise::None => Ok(()),
            MeasurementNoise::Fixed(values) | MeasurementNoise::PerTrial { values, .. } => {
                ensure_finite("noise", values)
            }
            MeasurementNoise::Sinusoid { amplitude, frequency, phase, phase_step } => {
                for (name, value) in [
                    ("noise.amplitude", amplitude),
                    ("noise.frequency", frequency),
                    ("noise.phase", phase),
                    ("noise.phase_step", phase_step),
                ] {
                    ensure_finite(name, &[*value])?;
                }
                Ok(())
            }
            MeasurementNoise::Gaussian { variance, .. } => check_variances(std::slice::from_ref(variance)),
            MeasurementNoise::GaussianChannels { variances, .. } => {
                if variances.is_empty() {
                    return Err(Error::argument("noise.variance", "is empty; give one variance per output channel"));
                }
                check_variances(variances)
            }
        }
    }

    /// The seed of a Gaussian noise (`None` for the deterministic kinds).
    pub fn seed(&self) -> Option<u64> {
        match self {
            MeasurementNoise::Gaussian { seed, .. } | MeasurementNoise::GaussianChannels { seed, .. } => Some(*seed),
            _ => None,
        }
    }

    /// The same noise with another seed (the deterministic kinds unchanged).
    pub fn with_seed(&self, seed: u64) -> MeasurementNoise {
        let mut out = self.clone();
        if let MeasurementNoise::Gaussian { seed: s, .. } | MeasurementNoise::GaussianChannels { seed: s, .. } =
            &mut out
        {
            *s = seed;
        }
        out
    }

    /// [`Self::validate`] for a plant with `channels` outputs: `dim` = N·p flat entries.
    pub fn validate_channels(&self, dim: usize, channels: usize, trials: usize) -> Result<()> {
        let shape = || format!("N·p = {}·{channels} = {dim} (an (N, p) array, time-major)", dim / channels.max(1));
        match self {
            MeasurementNoise::Fixed(q) if channels > 1 && q.len() != dim => {
                Err(Error::argument("noise", format!("has length {}, expected {}", q.len(), shape())))
            }
            MeasurementNoise::PerTrial { values, rows } if channels > 1 && *rows > 0 && values.len() != rows * dim => {
                Err(Error::argument(
                    "noise",
                    format!("has {rows} rows of {} entries, expected {} entries a row", values.len() / rows, shape()),
                ))
            }
            MeasurementNoise::GaussianChannels { variances, .. } if variances.len() != channels => {
                Err(Error::argument(
                    "noise.variance",
                    format!("has {} variances, expected one per output channel: p = {channels}", variances.len()),
                ))
            }
            _ => self.validate(dim, trials),
        }
    }

    /// Checks the noise against N samples and `trials` updates (trials + 1 measured trials).
    pub fn validate(&self, dim: usize, trials: usize) -> Result<()> {
        self.check_values()?;
        match self {
            MeasurementNoise::None | MeasurementNoise::Gaussian { .. } | MeasurementNoise::GaussianChannels { .. } => {
                Ok(())
            }
            MeasurementNoise::Fixed(q) => {
                if q.len() != dim {
                    return Err(Error::argument("noise", format!("has length {}, expected N = {dim}", q.len())));
                }
                Ok(())
            }
            MeasurementNoise::PerTrial { values, rows } => {
                if *rows == 0 || values.len() != rows * dim {
                    return Err(Error::argument(
                        "noise",
                        format!(
                            "has {rows} rows of {} columns, expected N = {dim} columns",
                            values.len() / rows.max(&1)
                        ),
                    ));
                }
                if *rows < trials + 1 {
                    return Err(Error::argument(
                        "noise",
                        format!("has {rows} rows, need trials + 1 = {} (one per measured trial)", trials + 1),
                    ));
                }
                Ok(())
            }
            MeasurementNoise::Sinusoid { frequency, phase, phase_step, .. } => {
                // The largest argument of sin in `add_to` must be finite too, or every sample is NaN.
                let widest = (std::f64::consts::TAU * frequency * dim as f64).abs()
                    + phase.abs()
                    + (trials as f64 * phase_step).abs();
                if !widest.is_finite() {
                    return Err(Error::argument(
                        "noise",
                        format!(
                            "the sinusoid's phase 2π·frequency·i + phase + j·phase_step overflows \
                             over N = {dim} samples and {trials} trials (frequency {frequency:e}, \
                             phase_step {phase_step:e})"
                        ),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Q_trial sample by sample, for a trial of `dim` samples ([`TrialNoise::add`]): the same
    /// values as [`Self::add_to`].
    pub fn for_trial(&self, trial: usize, dim: usize) -> TrialNoise<'_> {
        match self {
            MeasurementNoise::None => TrialNoise::None,
            MeasurementNoise::Fixed(q) => TrialNoise::Table(q),
            MeasurementNoise::PerTrial { values, .. } => TrialNoise::Table(&values[trial * dim..(trial + 1) * dim]),
            MeasurementNoise::Sinusoid { amplitude, frequency, phase, phase_step } => TrialNoise::Sinusoid {
                amplitude: *amplitude,
                omega: std::f64::consts::TAU * frequency,
                offset: phase + trial as f64 * phase_step,
            },
            MeasurementNoise::Gaussian { variance, seed, same_every_trial } => {
                let j = if *same_every_trial { 0 } else { trial as u64 };
                TrialNoise::Gaussian { sigma: variance.sqrt(), key: splitmix64(splitmix64(*seed) ^ j) }
            }
            MeasurementNoise::GaussianChannels { variances, seed, same_every_trial } => {
                let j = if *same_every_trial { 0 } else { trial as u64 };
                TrialNoise::GaussianChannels { variances, key: splitmix64(splitmix64(*seed) ^ j) }
            }
        }
    }

    /// The noise of experiment `experiment` (1 adjoint, 2 step) after trial `trial` of a
    /// model-free update, by (N1): `None` for a noise that repeats every run (it cancels in the
    /// experiment's difference y(u_j + δ) − y(u_j)), and for the per-trial table and the moving
    /// sinusoid, which [`Self::repeats_every_run`] callers refuse first.
    pub fn for_experiment(&self, trial: usize, experiment: u32) -> Option<TrialNoise<'_>> {
        let key = |seed: u64| splitmix64(splitmix64(splitmix64(seed) ^ trial as u64) ^ u64::from(experiment));
        match self {
            MeasurementNoise::Gaussian { variance, seed, same_every_trial: false } => {
                Some(TrialNoise::Gaussian { sigma: variance.sqrt(), key: key(*seed) })
            }
            MeasurementNoise::GaussianChannels { variances, seed, same_every_trial: false } => {
                Some(TrialNoise::GaussianChannels { variances, key: key(*seed) })
            }
            _ => None,
        }
    }

    /// Whether the noise is the same in every run (situation 1), so that it cancels in a
    /// difference of two runs; `Some(false)` for the seeded Gaussian that changes between runs,
    /// `None` for the kinds that define a value for trials only (a per-trial table, a sinusoid
    /// whose phase moves between trials).
    pub fn repeats_every_run(&self) -> Option<bool> {
        match self {
            MeasurementNoise::None | MeasurementNoise::Fixed(_) => Some(true),
            MeasurementNoise::Gaussian { same_every_trial, .. }
            | MeasurementNoise::GaussianChannels { same_every_trial, .. } => Some(*same_every_trial),
            MeasurementNoise::Sinusoid { phase_step, .. } => (*phase_step == 0.0).then_some(true),
            MeasurementNoise::PerTrial { .. } => None,
        }
    }

    /// `y += Q_trial`.
    pub fn add_to(&self, trial: usize, y: &mut [f64]) {
        let q = self.for_trial(trial, y.len());
        if !matches!(q, TrialNoise::None) {
            for (i, v) in y.iter_mut().enumerate() {
                *v = q.add(i, *v);
            }
        }
    }
}

/// Every variance finite and ≥ 0.
fn check_variances(variances: &[f64]) -> Result<()> {
    for variance in variances {
        if !(variance.is_finite() && *variance >= 0.0) {
            return Err(Error::argument("noise.variance", format!("must be finite and ≥ 0, got {variance}")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_published_sequence() {
        // Reference values of SplitMix64 seeded with 0 (state advances by the golden gamma).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn gaussian_noise_has_its_variance_and_is_reproducible() {
        let noise = MeasurementNoise::Gaussian { variance: 0.005, seed: 7, same_every_trial: false };
        let mut a = vec![0.0; 200_000];
        noise.add_to(3, &mut a);
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        let var = a.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / a.len() as f64;
        assert!(mean.abs() < 5.0 * (0.005f64 / 2e5).sqrt(), "{mean}");
        assert!((var / 0.005 - 1.0).abs() < 0.02, "{var}");
        let mut b = vec![0.0; 10];
        noise.add_to(3, &mut b);
        assert_eq!(&a[..10], &b[..]);
        let mut c = vec![0.0; 10];
        noise.add_to(4, &mut c);
        assert_ne!(b, c);
    }

    #[test]
    fn trial_noise_is_the_documented_q() {
        // Situations 1 and 2 of §4.2 in closed form, trial 2 of N = 37 samples.
        let n = 37;
        let table: Vec<f64> = (0..3 * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let sinusoid = |i: usize| 0.1 * (std::f64::consts::TAU * 0.03 * i as f64 + (0.2 + 2.0 * 0.5)).sin();
        type Expected<'a> = Box<dyn Fn(usize) -> f64 + 'a>;
        let cases: [(MeasurementNoise, Expected); 4] = [
            (MeasurementNoise::None, Box::new(|_| 0.0)),
            (MeasurementNoise::Fixed(table[..n].to_vec()), Box::new(|i| table[i])),
            (MeasurementNoise::PerTrial { values: table.clone(), rows: 3 }, Box::new(|i| table[2 * n + i])),
            (
                MeasurementNoise::Sinusoid { amplitude: 0.1, frequency: 0.03, phase: 0.2, phase_step: 0.5 },
                Box::new(sinusoid),
            ),
        ];
        for (noise, q) in cases {
            let mut y = vec![0.5; n];
            noise.add_to(2, &mut y);
            let expected: Vec<f64> = (0..n).map(|i| 0.5 + q(i)).collect();
            assert_eq!(y, expected, "{noise:?}");
        }
    }

    #[test]
    fn per_channel_gaussian_scales_the_same_draw() {
        // Channel r of flat entry i = t·p + r is σ_r times the standard draw at i; one channel
        // is the scalar Gaussian bit for bit.
        let (p, samples) = (3, 50);
        let variances = vec![0.5, 0.0, 2.0];
        let channels =
            MeasurementNoise::GaussianChannels { variances: variances.clone(), seed: 11, same_every_trial: false };
        let unit = MeasurementNoise::Gaussian { variance: 1.0, seed: 11, same_every_trial: false };
        let (mut y, mut z) = (vec![0.0; samples * p], vec![0.0; samples * p]);
        channels.add_to(4, &mut y);
        unit.add_to(4, &mut z);
        for (i, (a, b)) in y.iter().zip(&z).enumerate() {
            assert_eq!(*a, variances[i % p].sqrt() * b);
        }
        let one = MeasurementNoise::GaussianChannels { variances: vec![0.3], seed: 2, same_every_trial: true };
        let scalar = MeasurementNoise::Gaussian { variance: 0.3, seed: 2, same_every_trial: true };
        let (mut a, mut b) = (vec![1.0; 20], vec![1.0; 20]);
        one.add_to(5, &mut a);
        scalar.add_to(5, &mut b);
        assert_eq!(a, b);
        assert_eq!(channels.with_seed(3).seed(), Some(3));
    }

    #[test]
    fn experiment_draws_are_keyed_off_the_trial_and_independent() {
        // (N1): k_{j,e} = h(k_j ^ e); the trial's own draw is untouched.
        let noise = MeasurementNoise::Gaussian { variance: 2.0, seed: 5, same_every_trial: false };
        let Some(TrialNoise::Gaussian { sigma, key }) = noise.for_experiment(3, 2) else { panic!() };
        let TrialNoise::Gaussian { key: trial_key, .. } = noise.for_trial(3, 10) else { panic!() };
        assert_eq!(key, splitmix64(trial_key ^ 2));
        assert_eq!(sigma, 2f64.sqrt());
        let draws = |q: TrialNoise| (0..20_000).map(|i| q.add(i, 0.0)).collect::<Vec<f64>>();
        let (a, s, t) = (
            draws(noise.for_experiment(3, 1).unwrap()),
            draws(noise.for_experiment(3, 2).unwrap()),
            draws(noise.for_trial(3, 0)),
        );
        for (x, y) in [(&a, &s), (&a, &t), (&s, &t)] {
            let corr = x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>() / (2.0 * x.len() as f64);
            assert!(corr.abs() < 0.05, "{corr}");
        }
        for repeating in [
            MeasurementNoise::None,
            MeasurementNoise::Fixed(vec![1.0; 4]),
            MeasurementNoise::Gaussian { variance: 1.0, seed: 1, same_every_trial: true },
            MeasurementNoise::Sinusoid { amplitude: 1.0, frequency: 0.1, phase: 0.0, phase_step: 0.0 },
        ] {
            assert_eq!(repeating.repeats_every_run(), Some(true), "{repeating:?}");
            assert!(repeating.for_experiment(0, 1).is_none());
        }
        let moving = MeasurementNoise::Sinusoid { amplitude: 1.0, frequency: 0.1, phase: 0.0, phase_step: 0.1 };
        assert_eq!(moving.repeats_every_run(), None);
        assert_eq!(noise.repeats_every_run(), Some(false));
    }

    #[test]
    fn channel_shapes_are_named() {
        let message = |noise: MeasurementNoise| noise.validate_channels(20, 2, 3).unwrap_err().to_string();
        let wrong =
            message(MeasurementNoise::GaussianChannels { variances: vec![1.0; 3], seed: 0, same_every_trial: false });
        assert!(
            wrong.starts_with("noise.variance: has 3 variances, expected one per output channel: p = 2"),
            "{wrong}"
        );
        let wrong = message(MeasurementNoise::Fixed(vec![0.0; 10]));
        assert!(wrong.starts_with("noise: has length 10, expected N·p = 10·2 = 20"), "{wrong}");
        let wrong = message(MeasurementNoise::PerTrial { values: vec![0.0; 40], rows: 4 });
        assert!(wrong.starts_with("noise: has 4 rows of 10 entries, expected N·p = 10·2 = 20"), "{wrong}");
        let negative =
            MeasurementNoise::GaussianChannels { variances: vec![1.0, -1.0], seed: 0, same_every_trial: false };
        assert!(negative.check_values().is_err());
        assert!(MeasurementNoise::Fixed(vec![0.0; 20]).validate_channels(20, 2, 3).is_ok());
    }
}

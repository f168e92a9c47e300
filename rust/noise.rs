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
//! # ln and cos, branch-free (so that a block of draws runs in SIMD lanes)
//!
//! The logarithm and the cosine of the draw are evaluated here, not by the platform's libm, with
//! the same IEEE operations (+, −, ×, ÷, √, exact conversions; no fused multiply-add) on every
//! machine, so that a draw is the same number whether it is computed one at a time
//! ([`TrialNoise::add`]) or a block at a time in SIMD lanes ([`fill_standard_normal`], compiled
//! for AVX-512 and AVX2 with run-time dispatch): the results are bit-identical across machines and
//! paths, and within about 2 ulp of libm's (the NumPy reference, `np.log` and `np.cos`):
//!
//! ```text
//! ln x:   x = 2^k m, m ∈ [√2/2, √2) (exact), f = m − 1 (exact), s = f / (2 + f), z = s²,
//!         ln(1 + f) = 2 atanh s = (f − s f) + s T(z),  T(z) = 2 Σ_{i=1..10} z^i / (2i + 1),
//!         ln x = k ln2_hi + (ln(1 + f) + k ln2_lo)          (|s| ≤ 0.1716: truncation < 1e−18)
//! cos x:  k = ⌊x · 2/π + ½⌋, r = ((x − k P₁) − k P₂) − k P₃ (Cody–Waite, P₁ + P₂ + P₃ = π/2 to
//!         119 bits, k P₁ and k P₂ exact), |r| ≤ π/4, and by the quadrant k mod 4
//!         cos x = cos r, −sin r, −cos r, sin r,   Taylor series to r¹⁷ (sin) and r¹⁸ (cos)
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
#[inline(always)]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The standard normal sample (seed, trial, sample) of the module documentation.
#[inline(always)]
fn gaussian(key: u64, sample: u64) -> f64 {
    gaussians::<1>(key, sample)[0]
}

/// [`gaussian`] out of line: a sample loop that adds one draw at a time stays small.
#[inline(never)]
fn one_gaussian(key: u64, sample: u64) -> f64 {
    gaussian(key, sample)
}

/// How many draws [`fill_standard_normal`] computes side by side. One draw's ln and cos are
/// chains of about 30 dependent multiply-adds; every stage below runs over all `L` draws before
/// the next, so `L`/8 AVX-512 vectors (4 here) are in flight in each chain. That took about 20 %
/// off a draw (session 12): the division, the square root and the conversions, not the chains'
/// latency, are most of its cost. Per draw the operations, and so the bits, are those of `L` = 1.
const SIDE_BY_SIDE: usize = 32;

/// The standard normal draws of samples `first … first + L − 1` for trial key `key` (module
/// documentation), stage by stage over the `L` draws.
#[inline(always)]
fn gaussians<const L: usize>(key: u64, first: u64) -> [f64; L] {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let (mut u1, mut x) = ([0.0; L], [0.0; L]);
    for (j, (u1, x)) in u1.iter_mut().zip(x.iter_mut()).enumerate() {
        let sample = first + j as u64;
        let a = splitmix64(key ^ sample.wrapping_mul(2));
        let b = splitmix64(key ^ sample.wrapping_mul(2).wrapping_add(1));
        // (a >> 11) < 2⁵³: the conversion through i64 is exact (and vectorises).
        *u1 = (((a >> 11) + 1) as i64) as f64 * SCALE;
        *x = std::f64::consts::TAU * (((b >> 11) as i64) as f64 * SCALE);
    }
    let (ln_u1, cos_x) = (ln(u1), cos(x));
    let mut out = [0.0; L];
    for (o, (l, c)) in out.iter_mut().zip(ln_u1.iter().zip(&cos_x)) {
        *o = (-2.0 * l).sqrt() * c;
    }
    out
}

/// The polynomial with coefficients `coefficients` (highest degree first) at each `z`, by
/// Horner's rule from 0 (no fused multiply-add), all `L` values a step at a time.
#[inline(always)]
fn horner<const L: usize>(coefficients: &[f64], z: &[f64; L]) -> [f64; L] {
    let mut acc = [0.0; L];
    for c in coefficients {
        for (a, z) in acc.iter_mut().zip(z) {
            *a = *a * z + c;
        }
    }
    acc
}

/// ln x for positive normal x, each entry (module documentation; no branches).
#[inline(always)]
fn ln<const L: usize>(x: [f64; L]) -> [f64; L] {
    const LN2_HI: f64 = 0.693_147_180_485_539_1; // ln 2 to 33 bits (0x3FE62E42FEF00000): k LN2_HI is exact
    const LN2_LO: f64 = 7.440_617_110_012_397e-11; // ln 2 − LN2_HI, rounded
    const T: [f64; 10] = [
        2.0 / 21.0,
        2.0 / 19.0,
        2.0 / 17.0,
        2.0 / 15.0,
        2.0 / 13.0,
        2.0 / 11.0,
        2.0 / 9.0,
        2.0 / 7.0,
        2.0 / 5.0,
        2.0 / 3.0,
    ];
    let (mut k, mut f, mut s, mut z) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L]);
    for j in 0..L {
        let bits = x[j].to_bits();
        let mut kj = ((bits >> 52) as i64 - 1023) as f64;
        let mut m = f64::from_bits((bits & 0x000F_FFFF_FFFF_FFFF) | 0x3FF0_0000_0000_0000);
        let big = m > std::f64::consts::SQRT_2;
        m = if big { m * 0.5 } else { m };
        kj += if big { 1.0 } else { 0.0 };
        k[j] = kj;
        f[j] = m - 1.0;
        s[j] = f[j] / (2.0 + f[j]);
        z[j] = s[j] * s[j];
    }
    let t = horner(&T, &z);
    std::array::from_fn(|j| {
        let t = t[j] * z[j];
        k[j] * LN2_HI + ((f[j] - s[j] * f[j] + s[j] * t) + k[j] * LN2_LO)
    })
}

/// cos x for 0 ≤ x < 2π, each entry (module documentation; no branches).
#[inline(always)]
fn cos<const L: usize>(x: [f64; L]) -> [f64; L] {
    const P1: f64 = 1.570_796_326_734_125_6; // π/2 to 33 bits (0x3FF921FB54400000)
    const P2: f64 = 6.077_100_506_303_966e-11; // the next 33 bits (0x3DD0B4611A600000)
    const P3: f64 = 2.022_266_248_795_950_6e-21; // the rest, rounded (0x3BA3198A2E037073)

    // (−1)^i/(2i+1)! for i = 8 … 1 (sin) and (−1)^i/(2i)! for i = 9 … 1 (cos): the factorials
    // are exact in f64, so each coefficient is rounded once.
    const SIN: [f64; 8] = [
        1.0 / 355_687_428_096_000.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 39_916_800.0,
        1.0 / 362_880.0,
        -1.0 / 5_040.0,
        1.0 / 120.0,
        -1.0 / 6.0,
    ];
    const COS: [f64; 9] = [
        -1.0 / 6_402_373_705_728_000.0,
        1.0 / 20_922_789_888_000.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 479_001_600.0,
        -1.0 / 3_628_800.0,
        1.0 / 40_320.0,
        -1.0 / 720.0,
        1.0 / 24.0,
        -1.0 / 2.0,
    ];
    let (mut k, mut r, mut z) = ([0i64; L], [0.0; L], [0.0; L]);
    for j in 0..L {
        k[j] = (x[j] * std::f64::consts::FRAC_2_PI + 0.5) as i64;
        let kf = k[j] as f64;
        r[j] = ((x[j] - kf * P1) - kf * P2) - kf * P3;
        z[j] = r[j] * r[j];
    }
    let (sin_t, cos_t) = (horner(&SIN, &z), horner(&COS, &z));
    std::array::from_fn(|j| {
        let sin = r[j] + r[j] * z[j] * sin_t[j];
        let cos = 1.0 + z[j] * cos_t[j];
        let value = if k[j] & 1 == 0 { cos } else { sin };
        if (k[j] + 1) & 2 == 0 {
            value
        } else {
            -value
        }
    })
}

/// `out[i]` = the standard normal draw of sample `first + i` for trial key `key` (the module
/// documentation's formula without σ), [`SIDE_BY_SIDE`] at a time: the loop runs in SIMD lanes
/// where the machine has AVX-512 or AVX2 (dispatched at run time), with the same values as
/// [`gaussian`].
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
pub fn fill_standard_normal(key: u64, first: u64, out: &mut [f64]) {
    let mut blocks = out.chunks_exact_mut(SIDE_BY_SIDE);
    let mut sample = first;
    for block in &mut blocks {
        block.copy_from_slice(&gaussians::<SIDE_BY_SIDE>(key, sample));
        sample += SIDE_BY_SIDE as u64;
    }
    for (i, o) in blocks.into_remainder().iter_mut().enumerate() {
        *o = gaussian(key, sample + i as u64);
    }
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
            TrialNoise::Gaussian { sigma, key } => y + sigma * one_gaussian(key, i as u64),
            TrialNoise::GaussianChannels { variances, key } => {
                y + variances[i % variances.len()].sqrt() * one_gaussian(key, i as u64)
            }
        }
    }
}

impl<'a> TrialNoise<'a> {
    /// This noise over `dim` samples as a table where that is cheaper: a Gaussian drawn into
    /// `buffer` a block at a time ([`fill_standard_normal`], SIMD) and scaled, entry i = σ·g(i),
    /// the product [`Self::add`] adds (so `Table` entry plus y is bit for bit `add(i, y)`); the
    /// other kinds unchanged. `buffer` is resized to `dim` for a Gaussian and left alone
    /// otherwise. The one conversion of [`MeasurementNoise::for_trial_in`] and
    /// [`MeasurementNoise::for_experiment_in`].
    pub fn tabulated(self, dim: usize, buffer: &'a mut Vec<f64>) -> TrialNoise<'a> {
        match self {
            TrialNoise::Gaussian { sigma, key } => {
                buffer.clear();
                buffer.resize(dim, 0.0);
                gaussian_block(sigma, key, 0, buffer);
                TrialNoise::Table(buffer)
            }
            TrialNoise::GaussianChannels { variances, key } => {
                draw_into(buffer, dim, key);
                for (i, v) in buffer.iter_mut().enumerate() {
                    *v *= variances[i % variances.len()].sqrt();
                }
                TrialNoise::Table(buffer)
            }
            other => other,
        }
    }
}

/// `out[i]` = σ·g(first + i), entries `first …` of the table [`TrialNoise::tabulated`] makes of
/// a [`TrialNoise::Gaussian`] with σ = `sigma` and key `key` (so that a table made a block at a
/// time, as the batched sweep of [`crate::batch`] does, is the same numbers).
pub(crate) fn gaussian_block(sigma: f64, key: u64, first: usize, out: &mut [f64]) {
    fill_standard_normal(key, first as u64, out);
    out.iter_mut().for_each(|v| *v *= sigma);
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

    /// [`Self::for_trial`] with a Gaussian trial drawn into `buffer` a block at a time
    /// ([`fill_standard_normal`], SIMD) and returned as a table: the same values, computed
    /// several times faster than one draw per [`TrialNoise::add`]. `buffer` is resized to `dim`
    /// for a Gaussian noise and left alone otherwise.
    pub fn for_trial_in<'a>(&'a self, trial: usize, dim: usize, buffer: &'a mut Vec<f64>) -> TrialNoise<'a> {
        self.for_trial(trial, dim).tabulated(dim, buffer)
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

    /// [`Self::for_experiment`] over `dim` samples with a Gaussian drawn into `buffer` a block
    /// at a time ([`TrialNoise::tabulated`]): the same values as one draw per
    /// [`TrialNoise::add`], several times faster.
    pub fn for_experiment_in<'a>(
        &'a self,
        trial: usize,
        experiment: u32,
        dim: usize,
        buffer: &'a mut Vec<f64>,
    ) -> Option<TrialNoise<'a>> {
        self.for_experiment(trial, experiment).map(|q| q.tabulated(dim, buffer))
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

/// `buffer` = the `dim` standard normal draws of trial key `key`.
fn draw_into(buffer: &mut Vec<f64>, dim: usize, key: u64) {
    buffer.clear();
    buffer.resize(dim, 0.0);
    fill_standard_normal(key, 0, buffer);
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
    fn ln_and_cos_are_within_two_ulp_of_libm() {
        // On the draw's whole domain and beyond: u₁ ∈ (0, 1] at every binade down to 2⁻¹⁰⁶, 2π u₂ over
        // [0, 2π), including the points next to the zeros of cos, where only an accurate
        // reduction keeps the relative error small.
        let ulps = |a: f64, b: f64| ((a - b) / (b.abs() * f64::EPSILON)).abs();
        let mut state = 17u64;
        let mut next = || {
            state = splitmix64(state);
            state
        };
        for _ in 0..200_000 {
            // A 53-bit fraction in (0, 1] moved into a random binade down to 2⁻¹⁰⁶ (still normal).
            let u1 = (((next() >> 11) + 1) as f64) * 2f64.powi(-53) * 2f64.powi(-((next() % 54) as i32));
            if u1 != 1.0 {
                assert!(ulps(ln([u1])[0], u1.ln()) <= 2.0, "ln {u1:e}: {} vs {}", ln([u1])[0], u1.ln());
            }
            let x = std::f64::consts::TAU * ((next() >> 11) as f64) * 2f64.powi(-53);
            assert!(ulps(cos([x])[0], x.cos()) <= 2.0, "cos {x:e}: {} vs {}", cos([x])[0], x.cos());
        }
        assert_eq!(ln([1.0])[0], 0.0);
        for k in 1..4 {
            // The doubles nearest k π/2: cos there is about 6e−17 and must keep its digits.
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            for y in [f64::from_bits(x.to_bits() - 1), x, f64::from_bits(x.to_bits() + 1)] {
                assert!(ulps(cos([y])[0], y.cos()) <= 2.0, "cos {y:e}: {} vs {}", cos([y])[0], y.cos());
            }
        }
    }

    #[test]
    fn the_split_constants_are_the_bits_they_name() {
        // The decimal literals above (f64::from_bits is not const at the crate's MSRV).
        let bits = [0x3FE6_2E42_FEF0_0000u64, 0x3FF9_21FB_5440_0000, 0x3DD0_B461_1A60_0000, 0x3BA3_198A_2E03_7073];
        let values = [
            0.693_147_180_485_539_1f64,
            1.570_796_326_734_125_6,
            6.077_100_506_303_966e-11,
            2.022_266_248_795_950_6e-21,
        ];
        for (b, v) in bits.iter().zip(values) {
            assert_eq!(v.to_bits(), *b);
        }
        // ln 2 and π/2 to 119 bits: the parts sum to the f64 constants.
        assert_eq!(values[0] + 7.440_617_110_012_397e-11, std::f64::consts::LN_2);
        assert_eq!(values[1] + values[2] + values[3], std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn a_block_of_draws_is_the_draws_one_at_a_time() {
        // fill_standard_normal (SIMD where the machine has it) against gaussian, bit for bit,
        // on a length that is no multiple of the vector width and from an offset.
        let key = splitmix64(splitmix64(9) ^ 4);
        let mut block = vec![0.0; 1003];
        fill_standard_normal(key, 5, &mut block);
        for (i, v) in block.iter().enumerate() {
            assert_eq!(v.to_bits(), gaussian(key, 5 + i as u64).to_bits(), "draw {i}");
        }
        let noise = MeasurementNoise::GaussianChannels { variances: vec![0.3, 2.0], seed: 9, same_every_trial: false };
        let mut buffer = Vec::new();
        let table = noise.for_trial_in(4, 1002, &mut buffer);
        let direct = noise.for_trial(4, 1002);
        for i in 0..1002 {
            assert_eq!(table.add(i, 0.25).to_bits(), direct.add(i, 0.25).to_bits(), "entry {i}");
        }
    }

    /// A digest of the bits of 3 × 10 007 draws (keys of seeds 0, 7 and 2⁶³, trial 3, from
    /// sample 11), recorded with the one-draw-at-a-time implementation of session 11: a change of
    /// how the draws are computed must keep every bit.
    const DRAWS_DIGEST: u64 = 0xe1d1_9c01_859d_67cb;

    #[test]
    fn the_draws_are_the_recorded_bits() {
        let mut digest = 0u64;
        for seed in [0u64, 7, 1 << 63] {
            let key = splitmix64(splitmix64(seed) ^ 3);
            let mut block = vec![0.0; 10_007];
            fill_standard_normal(key, 11, &mut block);
            for v in block {
                digest = splitmix64(digest ^ v.to_bits());
            }
        }
        assert_eq!(digest, DRAWS_DIGEST, "digest {digest:#x}");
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
    fn experiment_tables_are_the_draws_one_at_a_time() {
        // for_experiment_in (a block at a time, σ·g in a table) against for_experiment (one
        // draw per add), bit for bit, signed zeros included (σ = 0, y = ±0).
        for noise in [
            MeasurementNoise::Gaussian { variance: 0.3, seed: 5, same_every_trial: false },
            MeasurementNoise::Gaussian { variance: 0.0, seed: 6, same_every_trial: false },
            MeasurementNoise::GaussianChannels { variances: vec![0.5, 0.0, 2.0], seed: 7, same_every_trial: false },
        ] {
            let mut buffer = vec![1.0; 3];
            for (trial, experiment) in [(0, 1), (3, 1), (3, 2)] {
                let scalar = noise.for_experiment(trial, experiment).unwrap();
                let table = noise.for_experiment_in(trial, experiment, 1001, &mut buffer).unwrap();
                assert!(matches!(table, TrialNoise::Table(q) if q.len() == 1001));
                for i in 0..1001 {
                    for y in [0.0, -0.0, 0.25] {
                        assert_eq!(table.add(i, y).to_bits(), scalar.add(i, y).to_bits(), "{noise:?} {i}");
                    }
                }
            }
        }
        let repeating = MeasurementNoise::Gaussian { variance: 1.0, seed: 1, same_every_trial: true };
        assert!(repeating.for_experiment_in(0, 1, 10, &mut Vec::new()).is_none());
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

//! Computed order tracking (spec "Front end" step 2): resample a uniformly sampled signal to a
//! fixed number of samples per shaft revolution between consecutive valid tach pulses.
//!
//! Two models of the shaft angle between pulses:
//! * [`AngleModel::Linear`]: constant speed within each revolution, t(θ) linear between pulses.
//! * [`AngleModel::Cubic`] (default): t(θ) a C¹ cubic Hermite spline through the pulse times with
//!   central-difference tangents (Catmull-Rom in the revolution index). It follows a speed ramp
//!   exactly to second order, so a slowly varying speed does not smear the orders.
//!
//! Two interpolators of the signal at the (non-integer) sample positions:
//! * [`Interpolator::WindowedSinc`] (default, half-width 16 samples, Blackman window, weights
//!   normalised to unit DC gain): band-limited reconstruction, flat to < 0.1 % up to ~0.4 fs, which
//!   the 1 % sideband accuracy needs at the 2nd and 3rd mesh harmonics.
//! * [`Interpolator::CatmullRom`]: 4-tap cubic, cheap but attenuating (several % above ~0.15 fs);
//!   adequate only when the band of interest is well below fs/10.
//!
//! No anti-alias filter is applied: choose `samples_per_rev` so that `samples_per_rev · f_shaft`
//! stays above twice the highest frequency of interest (the angle-domain sample rate), or low-pass
//! the signal first. Revolutions across a tach [`super::tach::Gap`] are skipped, as are revolutions
//! whose interpolation support leaves the record.

use super::error::{check_finite, check_positive, DiagError, DiagResult};
use super::tach::ValidatedTach;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::f64::consts::PI;
use std::rc::Rc;

/// How the signal is interpolated between samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Interpolator {
    /// Blackman-windowed sinc, `2·half_width` taps: x(s) = Σ_j x_j sinc(s − j) w((s − j)/H) / Σ w.
    WindowedSinc {
        /// Half-width H of the kernel in samples (≥ 2).
        half_width: usize,
    },
    /// Catmull-Rom (Keys a = −0.5) 4-tap cubic.
    CatmullRom,
}

/// How the shaft angle is modelled between pulses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AngleModel {
    /// Constant speed within a revolution.
    Linear,
    /// Cubic Hermite t(θ) through the pulse times (central-difference tangents).
    Cubic,
}

/// Order-tracking settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrderTrackConfig {
    /// Samples per revolution in the angle domain (≥ 8).
    pub samples_per_rev: usize,
    /// Signal interpolator.
    pub interpolator: Interpolator,
    /// Angle model between pulses.
    pub angle_model: AngleModel,
}

impl Default for OrderTrackConfig {
    /// 512 samples/rev, windowed sinc (H = 16), cubic angle.
    fn default() -> Self {
        Self {
            samples_per_rev: 512,
            interpolator: Interpolator::WindowedSinc { half_width: 16 },
            angle_model: AngleModel::Cubic,
        }
    }
}

/// An angle-domain signal: `n_revs()` whole revolutions of `samples_per_rev` samples each,
/// concatenated; sample j of revolution k is at shaft angle 2π(k + j/samples_per_rev) after the
/// pulse that starts it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AngleSignal {
    /// Samples per revolution.
    pub samples_per_rev: usize,
    /// Concatenated revolutions.
    pub data: Vec<f64>,
    /// Time (s) of the pulse that starts each revolution.
    pub rev_start_s: Vec<f64>,
    /// Number of each revolution counted from the first pulse, the missing pulses of tach
    /// gaps included: consecutive numbers are contiguous in angle.
    pub rev_number: Vec<usize>,
}

impl AngleSignal {
    /// Number of whole revolutions.
    pub fn n_revs(&self) -> usize {
        self.rev_start_s.len()
    }

    /// Revolution `k`, or `None` past the end.
    pub fn revolution(&self, k: usize) -> Option<&[f64]> {
        let s = self.samples_per_rev;
        self.data.get(k * s..(k + 1) * s)
    }
}

/// sinc(x) = sin(πx)/(πx) (the direct form, the reference for [`SincTaps`]).
#[cfg(test)]
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

impl Interpolator {
    /// Value at fractional sample position `s`; `None` if the support leaves `x`. For one
    /// value: [`order_track`] prepares the kernel's tables once per record instead.
    pub fn eval(&self, x: &[f64], s: f64) -> Option<f64> {
        Kernel::of(self).eval(x, s)
    }
}

/// An [`Interpolator`] with its tables: what depends only on the half-width, computed once per
/// thread ([`SincPoly::shared`]).
enum Kernel {
    WindowedSinc(Rc<SincPoly>),
    CatmullRom,
}

impl Kernel {
    fn of(interpolator: &Interpolator) -> Self {
        match *interpolator {
            Interpolator::WindowedSinc { half_width } => {
                Kernel::WindowedSinc(SincPoly::shared(half_width))
            }
            Interpolator::CatmullRom => Kernel::CatmullRom,
        }
    }

    fn reach(&self) -> (usize, usize) {
        match self {
            Kernel::WindowedSinc(taps) => (taps.h - 1, taps.h),
            Kernel::CatmullRom => (1, 2),
        }
    }

    /// Value at fractional sample position `s`; `None` if the support leaves `x`.
    fn eval(&self, x: &[f64], s: f64) -> Option<f64> {
        let (i, f) = self.split(x.len(), s)?;
        Some(match self {
            Kernel::WindowedSinc(taps) => taps.eval(x, i, f),
            Kernel::CatmullRom => catmull_rom(&x[i - 1..i + 3], f),
        })
    }

    /// (⌊s⌋, s − ⌊s⌋) where the support around `s` lies inside `len` samples.
    #[inline(always)]
    fn split(&self, len: usize, s: f64) -> Option<(usize, f64)> {
        let (before, after) = self.reach();
        // ⌊s⌋ ≥ before and ⌊s⌋ + after < len, the bounds being integers; then ⌊s⌋ is the
        // truncation (s ≥ 0), which needs no call to libm's `floor` (SSE2 has no rounding).
        if !(s >= before as f64 && s < len as f64 - after as f64) {
            return None;
        }
        // Through i64: one instruction each way (s ≥ 0 and below a length were just checked),
        // where usize ↔ f64 takes a sequence.
        let i = s as i64;
        Some((i as usize, s - i as f64))
    }

    /// [`Kernel::push_channels`] at each of `group` in order; one channel through the
    /// windowed sinc is evaluated at all of them in one body ([`SincPoly::eval_group`]), the
    /// same values.
    fn push_group(
        &self,
        xs: &[&[f64]],
        len: usize,
        group: [f64; GROUP],
        out: &mut [Vec<f64>],
    ) -> bool {
        if let (Kernel::WindowedSinc(taps), [x], [o]) = (self, xs, &mut *out) {
            let split = group.map(|s| self.split(len, s));
            if split.iter().all(Option::is_some) {
                let at = split.map(|p| p.unwrap_or_default());
                o.extend(taps.eval_group(x, at));
                return true;
            }
        }
        group.iter().all(|&s| self.push_channels(xs, len, s, out))
    }

    /// Each of `xs` (all of `len` samples) at position `s`, pushed onto its `out`, each value
    /// equal bit for bit to [`Kernel::eval`]'s: the windowed sinc's weights depend only on the
    /// position, so they are computed once for all channels. False if the support leaves
    /// the record (nothing pushed).
    fn push_channels(&self, xs: &[&[f64]], len: usize, s: f64, out: &mut [Vec<f64>]) -> bool {
        let Some((i, f)) = self.split(len, s) else {
            return false;
        };
        match self {
            Kernel::WindowedSinc(taps) => taps.push_channels(xs, i, f, out),
            Kernel::CatmullRom => {
                for (x, o) in xs.iter().zip(out.iter_mut()) {
                    o.push(catmull_rom(&x[i - 1..i + 3], f));
                }
            }
        }
        true
    }
}

/// Cells of [`SincPoly`] over the fraction f ∈ [0, 1).
const POLY_CELLS: usize = 16;

/// Degree of [`SincPoly`]'s polynomial in each cell, evaluated by [`estrin_quad`] (written for
/// this degree). With 16 cells the node's table is 16 × 8 × 32 doubles, 32 KiB.
const POLY_DEGREE: usize = 7;

/// The Blackman-windowed sinc's normalised weights k_m(f) = w_m(f) / Σ_j w_j(f) (taps
/// m = 0 .. 2H − 1, w_m = Blackman(u_m)·sinc(d_m), d_m = f + H − 1 − m, u_m = πd_m/H) as
/// piecewise polynomials in f: a polyphase table that interpolates between its phases.
///
/// Each k_m is an entire function of f (the sinc's 1/d poles cancel in the ratio) whose n-th
/// derivative is below ≈ πⁿ, so its Chebyshev interpolant of degree D = [`POLY_DEGREE`] on each
/// of the P = [`POLY_CELLS`] cells of width 1/P is within
/// π^(D+1) / ((D+1)! 2^D (2P)^(D+1)) ≈ 2·10⁻¹⁵ of it (Trefethen, *Approximation Theory and
/// Approximation Practice*, ch. 7–8): round-off, a few ulp of a weight. A value then costs D
/// fused multiply-adds per tap in Estrin's scheme ([`estrin_quad`]) and one for its product,
/// independent across taps, and no division, sine or cosine; the weights sum to 1 to
/// round-off (DC is kept).
///
/// Every multiply-add is fused (IEEE 754 fusedMultiplyAdd, one rounding): the FMA build's
/// `vfmadd` and the baseline build's [`f64::mul_add`] round alike, so both builds give the
/// same values bit for bit (the baseline's `mul_add` is a libm call on an x86-64 without FMA:
/// slow, but exact).
struct SincPoly {
    h: usize,
    /// Taps rounded up to a multiple of [`SINC_LANES`] (the padding taps have zero weight).
    taps: usize,
    /// Coefficients of s^k of taps 4q .. 4q + 3 in cell c at `(c·(D + 1) + k)·taps/4 + q`,
    /// s = 2(fP − c) − 1 ∈ [−1, 1) the cell's local variable.
    coef: Vec<[f64; SINC_LANES]>,
    /// Whether [`SincPoly::eval`] runs its AVX + FMA build (decided once, at construction).
    fma: bool,
}

thread_local! {
    /// The tables built on this thread, one per half-width (a node uses one).
    static SINC_POLYS: RefCell<Vec<Rc<SincPoly>>> = const { RefCell::new(Vec::new()) };
}

impl SincPoly {
    /// This thread's table of half-width `h`, built on first use (≈ 5000 kernel evaluations).
    fn shared(h: usize) -> Rc<SincPoly> {
        SINC_POLYS.with(|tables| {
            let mut tables = tables.borrow_mut();
            if let Some(t) = tables.iter().find(|t| t.h == h) {
                return Rc::clone(t);
            }
            let t = Rc::new(SincPoly::new(h));
            tables.push(Rc::clone(&t));
            t
        })
    }

    fn new(h: usize) -> Self {
        let taps = (2 * h).div_ceil(SINC_LANES) * SINC_LANES;
        let nodes = POLY_DEGREE + 1;
        let nf = nodes as f64;
        // Chebyshev points s_n = cos(π(n + ½)/(D + 1)) and the monomial coefficients of
        // T_0 … T_D (integers, exact in f64).
        let s_nodes: Vec<f64> = (0..nodes)
            .map(|n| (PI * (n as f64 + 0.5) / nf).cos())
            .collect();
        let mut cheb = vec![vec![0.0; nodes]; nodes];
        cheb[0][0] = 1.0;
        if nodes > 1 {
            cheb[1][1] = 1.0;
        }
        for j in 2..nodes {
            for k in 0..nodes {
                let up = if k > 0 { 2.0 * cheb[j - 1][k - 1] } else { 0.0 };
                cheb[j][k] = up - cheb[j - 2][k];
            }
        }
        let mut coef = vec![[0.0; SINC_LANES]; POLY_CELLS * nodes * taps / SINC_LANES];
        let mut values = vec![vec![0.0; 2 * h]; nodes];
        for c in 0..POLY_CELLS {
            for (v, &sn) in values.iter_mut().zip(&s_nodes) {
                let f = (c as f64 + 0.5 * (sn + 1.0)) / POLY_CELLS as f64;
                normalised_weights(h, f, v);
            }
            for m in 0..2 * h {
                // Chebyshev coefficients a_j = (2/(D+1)) Σ_n k_m(s_n) T_j(s_n) (a_0 halved),
                // then Σ_j a_j T_j in powers of s.
                for (j, cheb_j) in cheb.iter().enumerate().take(nodes) {
                    let a = values
                        .iter()
                        .enumerate()
                        .map(|(n, v)| v[m] * (PI * j as f64 * (n as f64 + 0.5) / nf).cos())
                        .sum::<f64>()
                        * (if j == 0 { 1.0 } else { 2.0 } / nf);
                    for (k, &t) in cheb_j.iter().enumerate() {
                        let at = (c * nodes + k) * taps + m;
                        coef[at / SINC_LANES][at % SINC_LANES] += a * t;
                    }
                }
            }
        }
        SincPoly {
            h,
            taps,
            coef,
            fma: fma_available(),
        }
    }

    /// x(i + f), f ∈ [0, 1): Σ_m k_m(f) x_{i−H+1+m} over the 2H taps.
    fn eval(&self, x: &[f64], i: usize, f: f64) -> f64 {
        // At a sample (to 1e-12) every other tap's sinc vanishes.
        if f < 1e-12 {
            return x[i];
        }
        if f > 1.0 - 1e-12 {
            return x[i + 1];
        }
        #[cfg(target_arch = "x86_64")]
        if self.fma {
            // SAFETY: `fma` is set only where the running CPU has AVX and FMA.
            return unsafe { self.eval_fma(x, i, f) };
        }
        self.eval_lanes(x, i, f)
    }

    /// [`SincPoly::eval`] at each (i, f) of `at`, the same values: the node's half-width in
    /// one body ([`SincPoly::eval_group_fma`]), where the out-of-order core overlaps the
    /// independent chains of multiply-adds that one value alone leaves waiting on each other.
    fn eval_group(&self, x: &[f64], at: [(usize, f64); GROUP]) -> [f64; GROUP] {
        #[cfg(target_arch = "x86_64")]
        if self.fma && at.iter().all(|&(_, f)| (1e-12..=1.0 - 1e-12).contains(&f)) {
            // SAFETY: `fma` is set only where the running CPU has AVX and FMA.
            return unsafe { self.eval_group_fma(x, at) };
        }
        at.map(|(i, f)| self.eval(x, i, f))
    }

    /// [`SincPoly::eval_fma`] at each of `at` inside one body.
    ///
    /// # Safety
    /// The running CPU must have AVX and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,fma")]
    unsafe fn eval_group_fma(&self, x: &[f64], at: [(usize, f64); GROUP]) -> [f64; GROUP] {
        let operands = at.map(|(i, f)| self.operands(x, i, f));
        let node = operands.iter().all(|(cell, _, window)| {
            cell.len() == (POLY_DEGREE + 1) * NODE_QUADS && window.len() == NODE_QUADS * SINC_LANES
        });
        if !node {
            return at.map(|(i, f)| self.eval(x, i, f));
        }
        // SAFETY: the lengths were just checked; AVX and FMA are the caller's promise.
        let weights = operands.map(|(cell, s, _)| unsafe { weights_node_fma(cell, s) });
        std::array::from_fn(|k| unsafe { dot_node_weights_fma(&weights[k], operands[k].2) })
    }

    /// [`SincPoly::eval`] of each of `xs` at (i, f), pushed onto its `out`: the node's
    /// half-width computes the weights once ([`weights_fixed`]) and takes one dot product a
    /// channel ([`dot_weights`]), the same fused multiply-adds in the same order as
    /// [`dot_fixed`], so each value is [`SincPoly::eval`]'s bit for bit.
    fn push_channels(&self, xs: &[&[f64]], i: usize, f: f64, out: &mut [Vec<f64>]) {
        let quads = self.taps / SINC_LANES;
        if !(1e-12..=1.0 - 1e-12).contains(&f) || quads != NODE_QUADS || xs.len() == 1 {
            for (x, o) in xs.iter().zip(out.iter_mut()) {
                o.push(self.eval(x, i, f));
            }
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if self.fma {
            // SAFETY: `fma` is set only where the running CPU has AVX and FMA.
            unsafe { self.push_channels_fma(xs, i, f, out) };
            return;
        }
        self.push_node_channels(xs, i, f, out);
    }

    /// [`SincPoly::push_node_channels`] in explicit AVX + FMA registers: the weights once
    /// ([`weights_node_fma`]), a dot product a channel ([`dot_node_weights_fma`]), the same
    /// fused multiply-adds in the same order, so the same values.
    ///
    /// # Safety
    /// The running CPU must have AVX and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,fma")]
    unsafe fn push_channels_fma(&self, xs: &[&[f64]], i: usize, f: f64, out: &mut [Vec<f64>]) {
        let (cell, s, _) = self.operands(xs[0], i, f);
        let h = self.h;
        if cell.len() != (POLY_DEGREE + 1) * NODE_QUADS || 2 * h != NODE_QUADS * SINC_LANES {
            return self.push_node_channels(xs, i, f, out);
        }
        // SAFETY: the cell's length was just checked; AVX and FMA are the caller's promise.
        let w = unsafe { weights_node_fma(cell, s) };
        for (x, o) in xs.iter().zip(out.iter_mut()) {
            // SAFETY: the window holds 2H = 4·NODE_QUADS samples.
            o.push(unsafe { dot_node_weights_fma(&w, &x[i + 1 - h..=i + h]) });
        }
    }

    /// The node half-width's case of [`SincPoly::push_channels`]: weights once, a dot
    /// product a channel.
    #[inline(always)]
    fn push_node_channels(&self, xs: &[&[f64]], i: usize, f: f64, out: &mut [Vec<f64>]) {
        let (cell, s, _) = self.operands(xs[0], i, f);
        let w = weights_fixed::<NODE_QUADS>(cell, s);
        let h = self.h;
        for (x, o) in xs.iter().zip(out.iter_mut()) {
            o.push(dot_weights(&w, &x[i + 1 - h..=i + h]));
        }
    }

    /// [`SincPoly::eval_lanes`] compiled with AVX and FMA, the node's half-width in explicit
    /// 4-wide registers (the compiler's own vectorisation of [`dot_fixed`] shuffled lanes
    /// through memory). Fused multiply-adds lane by lane in [`dot_fixed`]'s order, so the
    /// values are the baseline build's bit for bit.
    ///
    /// # Safety
    /// The running CPU must have AVX and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,fma")]
    unsafe fn eval_fma(&self, x: &[f64], i: usize, f: f64) -> f64 {
        let (cell, s, window) = self.operands(x, i, f);
        if cell.len() == (POLY_DEGREE + 1) * NODE_QUADS && window.len() == NODE_QUADS * SINC_LANES {
            // SAFETY: the lengths were just checked; AVX and FMA are the caller's promise.
            return unsafe { dot_node_fma(cell, s, window) };
        }
        self.eval_lanes(x, i, f)
    }

    /// The cell's coefficients, its local variable s and the 2H samples of x(i + f).
    #[inline(always)]
    fn operands<'a>(
        &'a self,
        x: &'a [f64],
        i: usize,
        f: f64,
    ) -> (&'a [[f64; SINC_LANES]], f64, &'a [f64]) {
        let h = self.h;
        let pos = f * POLY_CELLS as f64;
        // f ∈ [0, 1), so pos ≥ 0: through i64, one instruction each way.
        let c = (pos as i64).min(POLY_CELLS as i64 - 1);
        let s = 2.0 * (pos - c as f64) - 1.0;
        let c = c as usize;
        let per_cell = (POLY_DEGREE + 1) * self.taps / SINC_LANES;
        (
            &self.coef[c * per_cell..(c + 1) * per_cell],
            s,
            &x[i + 1 - h..=i + h],
        )
    }

    #[inline(always)]
    fn eval_lanes(&self, x: &[f64], i: usize, f: f64) -> f64 {
        let (cell, s, window) = self.operands(x, i, f);
        let quads = self.taps / SINC_LANES;
        if quads == NODE_QUADS && window.len() == NODE_QUADS * SINC_LANES {
            return dot_fixed::<NODE_QUADS>(cell, s, window);
        }
        dot_any(cell, quads, s, window)
    }
}

/// Samples that [`resample_rev`] interpolates at once ([`Kernel::push_group`]).
const GROUP: usize = 4;

/// Quads of taps of the node's half-width 16, for which [`dot_fixed`] is compiled.
const NODE_QUADS: usize = 8;

/// Σ_m k_m(s) x_m for `Q` quads of taps and exactly 4Q samples: the weights of all taps
/// ([`weights_fixed`]), then the products summed as [`dot_any`] sums them ([`dot_weights`]).
#[inline(always)]
fn dot_fixed<const Q: usize>(cell: &[[f64; SINC_LANES]], s: f64, window: &[f64]) -> f64 {
    dot_weights(&weights_fixed::<Q>(cell, s), window)
}

/// The powers s, s², s⁴ of a cell's local variable that [`estrin_quad`] takes.
#[derive(Clone, Copy)]
struct EstrinPowers {
    s: f64,
    s2: f64,
    s4: f64,
}

impl EstrinPowers {
    #[inline(always)]
    fn of(s: f64) -> Self {
        let s2 = s * s;
        Self { s, s2, s4: s2 * s2 }
    }
}

/// The weights of quad `q` of a cell of `quads` quads (coefficient k of it at
/// `cell[k·quads + q]`): Σ_{k=0..7} a_k s^k by Estrin's scheme,
/// ((a₀ + a₁s) + (a₂ + a₃s)s²) + ((a₄ + a₅s) + (a₆ + a₇s)s²)s⁴, each step one fused
/// multiply-add.
///
/// Three dependent steps instead of Horner's seven, with the same count of operations (s² and
/// s⁴ aside, once per value). With |s| ≤ 1 and coefficients that fall with k, its rounding is
/// of Horner's size; the kernel test bounds the values against the exact formula.
/// [`dot_node_fma`] performs the same operations in the same order.
#[inline(always)]
fn estrin_quad(
    cell: &[[f64; SINC_LANES]],
    quads: usize,
    q: usize,
    p: EstrinPowers,
) -> [f64; SINC_LANES] {
    const _: () = assert!(POLY_DEGREE == 7, "estrin_quad is written for degree 7");
    let a = |k: usize| &cell[k * quads + q];
    let mut w = [0.0; SINC_LANES];
    for (l, wl) in w.iter_mut().enumerate() {
        let pair = |k: usize| a(k + 1)[l].mul_add(p.s, a(k)[l]);
        let low = pair(2).mul_add(p.s2, pair(0));
        let high = pair(6).mul_add(p.s2, pair(4));
        *wl = high.mul_add(p.s4, low);
    }
    w
}

/// The weights k_m(s) of `Q` quads of taps of one cell ([`estrin_quad`] for each).
#[inline(always)]
fn weights_fixed<const Q: usize>(cell: &[[f64; SINC_LANES]], s: f64) -> [[f64; SINC_LANES]; Q] {
    let p = EstrinPowers::of(s);
    std::array::from_fn(|q| estrin_quad(cell, Q, q, p))
}

/// Adds w·x of one quad lane by lane (fused) to the running sums: even quads to the first,
/// odd quads to the second (two chains of additions, not one).
#[inline(always)]
fn add_products(
    acc: &mut [[f64; SINC_LANES]; 2],
    q: usize,
    w: &[f64; SINC_LANES],
    x: &[f64; SINC_LANES],
) {
    let a = &mut acc[q % 2];
    for l in 0..SINC_LANES {
        a[l] = w[l].mul_add(x[l], a[l]);
    }
}

/// The two running sums of [`add_products`] added lane by lane, then the lanes pairwise.
#[inline(always)]
fn sum_products(acc: &[[f64; SINC_LANES]; 2]) -> f64 {
    let t: [f64; SINC_LANES] = std::array::from_fn(|l| acc[0][l] + acc[1][l]);
    (t[0] + t[1]) + (t[2] + t[3])
}

/// Σ_m w_m x_m over `Q` quads of weights and 4Q samples ([`add_products`], [`sum_products`]).
#[inline(always)]
fn dot_weights<const Q: usize>(w: &[[f64; SINC_LANES]; Q], window: &[f64]) -> f64 {
    let mut acc = [[0.0; SINC_LANES]; 2];
    for (q, (wq, xq)) in w.iter().zip(window.chunks_exact(SINC_LANES)).enumerate() {
        if let Ok(xq) = <&[f64; SINC_LANES]>::try_from(xq) {
            add_products(&mut acc, q, wq, xq);
        }
    }
    sum_products(&acc)
}

/// [`weights_fixed`] for [`NODE_QUADS`] quads in AVX registers: the same lane-wise fused
/// multiply-adds in the same order ([`estrin_quad`]).
///
/// # Safety
/// The running CPU must have AVX and FMA; `cell` holds (D + 1)·[`NODE_QUADS`] quads.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,fma")]
#[inline]
unsafe fn weights_node_fma(
    cell: &[[f64; SINC_LANES]],
    s: f64,
) -> [std::arch::x86_64::__m256d; NODE_QUADS] {
    use std::arch::x86_64::*;
    const Q: usize = NODE_QUADS;
    let p = EstrinPowers::of(s);
    let (s1, s2, s4) = (
        _mm256_set1_pd(p.s),
        _mm256_set1_pd(p.s2),
        _mm256_set1_pd(p.s4),
    );
    let c = cell.as_ptr().cast::<f64>();
    // Macros, not closures, so that every intrinsic sits in this function's body, compiled
    // with its target features.
    // SAFETY (all loads): within `cell` by the caller's length.
    macro_rules! a {
        ($k:expr, $q:expr) => {
            unsafe { _mm256_loadu_pd(c.add(($k * Q + $q) * SINC_LANES)) }
        };
    }
    macro_rules! pair {
        ($k:expr, $q:expr) => {
            _mm256_fmadd_pd(a!($k + 1, $q), s1, a!($k, $q))
        };
    }
    let mut w = [_mm256_setzero_pd(); Q];
    for (q, wq) in w.iter_mut().enumerate() {
        let low = _mm256_fmadd_pd(pair!(2, q), s2, pair!(0, q));
        let high = _mm256_fmadd_pd(pair!(6, q), s2, pair!(4, q));
        *wq = _mm256_fmadd_pd(high, s4, low);
    }
    w
}

/// [`dot_weights`] for [`NODE_QUADS`] quads in AVX registers: the same lane-wise fused
/// multiply-adds and adds in the same order ([`add_products`], [`sum_products`]).
///
/// # Safety
/// The running CPU must have AVX and FMA; `window` holds 4·[`NODE_QUADS`] samples.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,fma")]
#[inline]
unsafe fn dot_node_weights_fma(
    w: &[std::arch::x86_64::__m256d; NODE_QUADS],
    window: &[f64],
) -> f64 {
    use std::arch::x86_64::*;
    let mut acc = [_mm256_setzero_pd(); 2];
    for (q, wq) in w.iter().enumerate() {
        // SAFETY: within `window` by the caller's length.
        let xq = unsafe { _mm256_loadu_pd(window.as_ptr().add(q * SINC_LANES)) };
        acc[q % 2] = _mm256_fmadd_pd(*wq, xq, acc[q % 2]);
    }
    let mut t = [0.0; SINC_LANES];
    // SAFETY: `t` holds four doubles.
    unsafe { _mm256_storeu_pd(t.as_mut_ptr(), _mm256_add_pd(acc[0], acc[1])) };
    (t[0] + t[1]) + (t[2] + t[3])
}

/// [`dot_fixed`] for [`NODE_QUADS`] quads in AVX registers ([`weights_node_fma`], then
/// [`dot_node_weights_fma`]).
///
/// # Safety
/// The running CPU must have AVX and FMA; `cell` holds (D + 1)·[`NODE_QUADS`] quads and
/// `window` 4·[`NODE_QUADS`] samples.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,fma")]
unsafe fn dot_node_fma(cell: &[[f64; SINC_LANES]], s: f64, window: &[f64]) -> f64 {
    // SAFETY: the caller's lengths and features.
    unsafe { dot_node_weights_fma(&weights_node_fma(cell, s), window) }
}

/// [`dot_fixed`] for any number of quads and a window of up to 4·`quads` samples (the last
/// quad padded with zero samples).
#[inline(always)]
fn dot_any(cell: &[[f64; SINC_LANES]], quads: usize, s: f64, window: &[f64]) -> f64 {
    let p = EstrinPowers::of(s);
    let mut acc = [[0.0; SINC_LANES]; 2];
    for (q, xs) in window.chunks(SINC_LANES).enumerate() {
        let mut xq = [0.0; SINC_LANES];
        xq[..xs.len()].copy_from_slice(xs);
        add_products(&mut acc, q, &estrin_quad(cell, quads, q, p), &xq);
    }
    sum_products(&acc)
}

/// Whether the running CPU has AVX and FMA, which [`SincPoly`]'s fast build needs.
fn fma_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        crate::model::avx_available() && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The normalised weights k_m(f) of [`SincPoly`] by their definition, into `out` (2H values):
/// w_m = Blackman(u_m) (−1)^(H−1−m) / d_m, the common factor sin(πf)/π of the sinc left out
/// (it cancels in the ratio), libm's cosine at each tap.
fn normalised_weights(h: usize, f: f64, out: &mut [f64]) {
    let hf = h as f64;
    for (m, w) in out.iter_mut().enumerate() {
        let d = f + hf - 1.0 - m as f64;
        let u = PI * d / hf;
        let sign = if (h - 1 + m) % 2 == 0 { 1.0 } else { -1.0 };
        *w = (0.42 + 0.5 * u.cos() + 0.08 * (2.0 * u).cos()) * sign / d;
    }
    let sum: f64 = out.iter().sum();
    out.iter_mut().for_each(|w| *w /= sum);
}

/// The Blackman-windowed sinc's per-tap constants for half-width H, taps m = 0 .. 2H − 1: the
/// former kernel, the reference of [`SincPoly`].
///
/// Tap m sits at distance d = f + H − 1 − m from the point, so sin(πd) = (−1)^(H−1−m) sin(πf)
/// and the window phase u = πd/H = u₀ − mπ/H with u₀ = π(f + H − 1)/H: cos u =
/// cos u₀ cos(mπ/H) + sin u₀ sin(mπ/H). With cos(mπ/H), sin(mπ/H) and the signs tabulated,
/// a value costs two `sin`/`sin_cos` calls and independent taps (which vectorise) instead of a
/// rotation recurrence through all taps.
#[cfg(test)]
struct SincTaps {
    h: usize,
    /// The taps in groups of [`SINC_LANES`], the last padded with taps of zero weight.
    quads: Vec<TapQuad>,
    /// Whether [`SincTaps::eval`] runs its AVX build (decided once, at construction).
    avx: bool,
}

/// Taps summed side by side (the lanes of one AVX register).
const SINC_LANES: usize = 4;

/// The constants of [`SINC_LANES`] consecutive taps.
#[derive(Clone, Copy)]
#[cfg(test)]
struct TapQuad {
    cos: [f64; SINC_LANES],
    sin: [f64; SINC_LANES],
    /// (−1)^(H−1−m), 0 for padding.
    sign: [f64; SINC_LANES],
    /// H − 1 − m (½ for padding, never a zero distance).
    offset: [f64; SINC_LANES],
}

#[cfg(test)]
impl SincTaps {
    fn new(h: usize) -> Self {
        let hf = h as f64;
        let taps = 2 * h;
        let quads = (0..taps.div_ceil(SINC_LANES))
            .map(|q| {
                let mut quad = TapQuad {
                    cos: [0.0; SINC_LANES],
                    sin: [0.0; SINC_LANES],
                    sign: [0.0; SINC_LANES],
                    offset: [0.5; SINC_LANES],
                };
                for l in 0..SINC_LANES {
                    let m = q * SINC_LANES + l;
                    if m < taps {
                        let phase = PI * m as f64 / hf;
                        quad.cos[l] = phase.cos();
                        quad.sin[l] = phase.sin();
                        quad.sign[l] = if (h - 1 + m) % 2 == 0 { 1.0 } else { -1.0 };
                        quad.offset[l] = hf - 1.0 - m as f64;
                    }
                }
                quad
            })
            .collect();
        SincTaps {
            h,
            quads,
            avx: crate::model::avx_available(),
        }
    }

    /// x(i + f), f ∈ [0, 1): Σ_m w_m x_{i−H+1+m} / Σ_m w_m over the 2H taps, so the weights sum
    /// to 1 (exact DC).
    fn eval(&self, x: &[f64], i: usize, f: f64) -> f64 {
        // At a sample (to 1e-12) every other tap's sinc vanishes.
        if f < 1e-12 {
            return x[i];
        }
        if f > 1.0 - 1e-12 {
            return x[i + 1];
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx {
            // SAFETY: `avx` is set only where the running CPU has AVX.
            return unsafe { self.eval_avx(x, i, f) };
        }
        self.eval_lanes(x, i, f)
    }

    /// [`SincTaps::eval_lanes`] compiled with AVX: four taps per instruction. No FMA, so the
    /// values are the baseline build's bit for bit.
    ///
    /// # Safety
    /// The running CPU must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn eval_avx(&self, x: &[f64], i: usize, f: f64) -> f64 {
        self.eval_lanes(x, i, f)
    }

    #[inline(always)]
    fn eval_lanes(&self, x: &[f64], i: usize, f: f64) -> f64 {
        let h = self.h;
        let hf = h as f64;
        // sin(πd) = ±sin(πf) and the π of the sinc's denominator are common to every tap and
        // cancel in Σ w x / Σ w: they are left out, which also removes a `sin` per value.
        let (su0, cu0) = window_phase(f, hf);
        let mut acc = [0.0; SINC_LANES];
        let mut wsum = [0.0; SINC_LANES];
        // One phase for all taps: (cos u₀, sin u₀, f).
        let phase = [cu0, su0, f];
        let window = &x[i + 1 - h..=i + h];
        let mut chunks = window.chunks_exact(SINC_LANES);
        let mut quads = self.quads.iter();
        for (xq, t) in (&mut chunks).zip(&mut quads) {
            if let Ok(xq) = <&[f64; SINC_LANES]>::try_from(xq) {
                add_quad(t, xq, phase, &mut acc, &mut wsum);
            }
        }
        let rest = chunks.remainder();
        if let (false, Some(t)) = (rest.is_empty(), quads.next()) {
            let mut xq = [0.0; SINC_LANES];
            xq[..rest.len()].copy_from_slice(rest);
            add_quad(t, &xq, phase, &mut acc, &mut wsum);
        }
        acc.iter().sum::<f64>() / wsum.iter().sum::<f64>()
    }
}

/// Taylor coefficients of sin g / g in powers of g²: (−1)^k / (2k + 1)!.
#[cfg(test)]
const SIN_SERIES: [f64; 8] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
];

/// Taylor coefficients of cos g in powers of g²: (−1)^k / (2k)!.
#[cfg(test)]
const COS_SERIES: [f64; 9] = [
    1.0,
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// (sin u₀, cos u₀) of the window phase u₀ = π(f + H − 1)/H = π − g, g = π(1 − f)/H ≤ π/H:
/// sin u₀ = sin g, cos u₀ = −cos g, by their Taylor series to g¹⁵ and g¹⁶ for H ≥ 8 (Horner, multiplies and adds only), whose
/// next terms are below 10⁻²⁰ of the values there (libm's `sin_cos` for a smaller H). Plain
/// multiplies and adds, no FMA, so both builds agree bit for bit.
#[inline(always)]
#[cfg(test)]
fn window_phase(f: f64, hf: f64) -> (f64, f64) {
    if hf < 8.0 {
        return (PI * (f + hf - 1.0) / hf).sin_cos();
    }
    let g = PI * (1.0 - f) / hf;
    let g2 = g * g;
    let horner = |coefficients: &[f64]| coefficients.iter().rev().fold(0.0, |acc, &c| acc * g2 + c);
    let sin = g * horner(&SIN_SERIES);
    let cos = horner(&COS_SERIES);
    (sin, -cos)
}

/// Adds four taps' weights w and w·x to the lane sums (a function, not a closure, so that it
/// inlines into the AVX build).
#[inline(always)]
#[cfg(test)]
fn add_quad(
    t: &TapQuad,
    xq: &[f64; SINC_LANES],
    [cu0, su0, f]: [f64; 3],
    acc: &mut [f64; SINC_LANES],
    wsum: &mut [f64; SINC_LANES],
) {
    for l in 0..SINC_LANES {
        let cu = cu0 * t.cos[l] + su0 * t.sin[l];
        let blackman = 0.42 + 0.5 * cu + 0.08 * (2.0 * cu * cu - 1.0);
        let w = blackman * t.sign[l] / (f + t.offset[l]);
        acc[l] += w * xq[l];
        wsum[l] += w;
    }
}

/// Catmull-Rom cubic through p[0..4] at fraction f in [0, 1) between p[1] and p[2].
fn catmull_rom(p: &[f64], f: f64) -> f64 {
    let (a, b, c, d) = (p[0], p[1], p[2], p[3]);
    let f2 = f * f;
    0.5 * (2.0 * b
        + (c - a) * f
        + (2.0 * a - 5.0 * b + 4.0 * c - d) * f2
        + (3.0 * (b - c) + d - a) * f2 * f)
}

/// Tangent dt/dθ (θ in revolutions) at pulse `k` of the run `t[first..=last]`: central difference
/// inside, second-order one-sided at the run ends (first-order if the run has only 2 pulses).
fn tangent(t: &[f64], k: usize, first: usize, last: usize) -> f64 {
    if k > first && k < last {
        0.5 * (t[k + 1] - t[k - 1])
    } else if last - first < 2 {
        t[last] - t[first]
    } else if k == first {
        0.5 * (-3.0 * t[k] + 4.0 * t[k + 1] - t[k + 2])
    } else {
        0.5 * (3.0 * t[k] - 4.0 * t[k - 1] + t[k - 2])
    }
}

/// The weights of (t_k, m_k, t_{k+1}, m_{k+1}) in the time at fraction `u` ∈ [0,1) of the
/// revolution between pulses k and k+1: the cubic Hermite basis h₀₀, h₁₀, h₀₁, h₁₁.
fn hermite_basis(u: f64) -> [f64; 4] {
    let u2 = u * u;
    let u3 = u2 * u;
    [
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    ]
}

/// Time at fraction `u` ∈ [0,1) of the revolution between pulses k and k+1 (cubic Hermite),
/// from `u`'s [`hermite_basis`].
#[inline(always)]
fn hermite_time(t0: f64, t1: f64, m0: f64, m1: f64, basis: &[f64; 4]) -> f64 {
    basis[0] * t0 + basis[1] * m0 + basis[2] * t1 + basis[3] * m1
}

/// What the angle model needs at each sample j of a revolution of S samples, computed once
/// per record: u_j = j/S and, for the cubic model, its [`hermite_basis`].
struct RevolutionGrid {
    u: Vec<f64>,
    basis: Vec<[f64; 4]>,
}

impl RevolutionGrid {
    fn new(samples_per_rev: usize) -> Self {
        let u: Vec<f64> = (0..samples_per_rev)
            .map(|j| j as f64 / samples_per_rev as f64)
            .collect();
        let basis = u.iter().map(|&u| hermite_basis(u)).collect();
        Self { u, basis }
    }
}

fn check_config(cfg: &OrderTrackConfig) -> DiagResult<()> {
    if cfg.samples_per_rev < 8 {
        return Err(DiagError::InvalidParameter {
            name: "samples_per_rev",
            reason: "must be >= 8".into(),
        });
    }
    if let Interpolator::WindowedSinc { half_width } = cfg.interpolator {
        if !(2..=256).contains(&half_width) {
            return Err(DiagError::InvalidParameter {
                name: "half_width",
                reason: "must be in 2..=256".into(),
            });
        }
    }
    Ok(())
}

/// Resamples one revolution (pulses k → k+1) of every channel into its `out`; false if its
/// support leaves the record (then nothing of it is kept).
fn resample_rev(
    xs: &[&[f64]],
    clock: (f64, f64),
    times: (f64, f64, f64, f64),
    (model, grid): (AngleModel, &RevolutionGrid),
    kernel: &Kernel,
    out: &mut [Vec<f64>],
) -> bool {
    let (fs_hz, t0_s) = clock;
    let (ta, tb, ma, mb) = times;
    let len = xs[0].len();
    let start = out[0].len();
    let position = |j: usize| {
        let t = match model {
            AngleModel::Linear => ta + grid.u[j] * (tb - ta),
            AngleModel::Cubic => hermite_time(ta, tb, ma, mb, &grid.basis[j]),
        };
        (t - t0_s) * fs_hz
    };
    // A few samples at a time: their kernels are independent chains that overlap.
    let n = grid.u.len();
    let mut pushed = true;
    for j in (0..n - n % GROUP).step_by(GROUP) {
        let group: [f64; GROUP] = std::array::from_fn(|k| position(j + k));
        pushed = pushed && kernel.push_group(xs, len, group, out);
    }
    for j in n - n % GROUP..n {
        pushed = pushed && kernel.push_channels(xs, len, position(j), out);
    }
    if !pushed {
        out.iter_mut().for_each(|o| o.truncate(start));
    }
    pushed
}

/// Computed order tracking: x sampled at `fs_hz` with sample 0 at time `t0_s` (same clock as the
/// pulses) → whole revolutions of `samples_per_rev` samples, one per valid pulse interval.
///
/// Sample j of revolution k is x(t(k + j/S)), t(θ) from [`AngleModel`], x(·) from [`Interpolator`].
pub fn order_track(
    x: &[f64],
    fs_hz: f64,
    t0_s: f64,
    tach: &ValidatedTach,
    cfg: &OrderTrackConfig,
) -> DiagResult<AngleSignal> {
    let mut one = order_track_channels(&[x], fs_hz, t0_s, tach, cfg)?;
    Ok(one.remove(0))
}

/// [`order_track`] of several signals sampled together (one clock, one length, e.g. a
/// turbine's accelerometers): one angle-domain signal per channel, each equal bit for bit to
/// [`order_track`] of that channel alone. The resampling times and the interpolation weights
/// depend only on the tach and the clock, so they are computed once, and each channel costs
/// one dot product per sample.
pub fn order_track_channels(
    xs: &[&[f64]],
    fs_hz: f64,
    t0_s: f64,
    tach: &ValidatedTach,
    cfg: &OrderTrackConfig,
) -> DiagResult<Vec<AngleSignal>> {
    let Some(len) = xs.first().map(|x| x.len()) else {
        return Ok(Vec::new());
    };
    if let Some(other) = xs.iter().find(|x| x.len() != len) {
        return Err(DiagError::InvalidParameter {
            name: "channels",
            reason: format!(
                "channels tracked together need one length, got {len} and {}",
                other.len()
            ),
        });
    }
    for x in xs {
        check_finite(x, "signal")?;
    }
    check_positive(fs_hz, "fs_hz")?;
    check_config(cfg)?;
    let t = tach.times_s();
    let kernel = Kernel::of(&cfg.interpolator);
    let grid = RevolutionGrid::new(cfg.samples_per_rev);
    let mut data: Vec<Vec<f64>> = xs
        .iter()
        .map(|_| Vec::with_capacity(t.len() * cfg.samples_per_rev))
        .collect();
    let mut rev_start_s = Vec::with_capacity(t.len());
    let mut rev_number = Vec::with_capacity(t.len());
    for ((first, last), missing_before) in tach.segments().into_iter().zip(missing_before(tach)) {
        for k in first..last {
            let ma = tangent(t, k, first, last);
            let mb = tangent(t, k + 1, first, last);
            let times = (t[k], t[k + 1], ma, mb);
            let angle = (cfg.angle_model, &grid);
            if resample_rev(xs, (fs_hz, t0_s), times, angle, &kernel, &mut data) {
                rev_start_s.push(t[k]);
                rev_number.push(k + missing_before);
            }
        }
    }
    if rev_start_s.is_empty() {
        return Err(DiagError::NoRevolutions);
    }
    Ok(data
        .into_iter()
        .map(|data| AngleSignal {
            samples_per_rev: cfg.samples_per_rev,
            data,
            rev_start_s: rev_start_s.clone(),
            rev_number: rev_number.clone(),
        })
        .collect())
}

/// The pulses missing before each of `tach`'s segments (those of the gaps before it).
fn missing_before(tach: &ValidatedTach) -> Vec<usize> {
    let mut before = 0;
    let mut out = vec![0];
    for g in tach.gaps() {
        before += g.missing;
        out.push(before);
    }
    out
}

/// The angle-domain signal of the shaft geared to the tracked one, cut from the tracked
/// signal's samples instead of resampled again: with `teeth` teeth on the tracked shaft and
/// `geared_teeth` on the other, both shafts' angles are one mesh angle (θ_geared =
/// θ·teeth/geared_teeth), so at m = `samples_per_rev / teeth` samples per mesh period the
/// geared shaft's revolution j is the tracked samples j·geared_teeth·m … (j+1)·geared_teeth·m − 1,
/// counted from the first pulse, and starts at a whole mesh period. Revolution j is kept when
/// every tracked revolution it covers is there (none lost to a tach gap or to the record's
/// ends). Its start time is that of the tracked pulses, linear within the tracked revolution
/// (as [`crate::diagnostics::pipeline::derive_wheel_pulses`] gives the geared pulses).
///
/// `None` when `samples_per_rev` is not a whole number of samples per mesh period.
pub fn geared_angle_signal(
    tracked: &AngleSignal,
    teeth: usize,
    geared_teeth: usize,
) -> Option<AngleSignal> {
    let spr = tracked.samples_per_rev;
    if teeth == 0 || geared_teeth == 0 || spr % teeth != 0 {
        return None;
    }
    let geared_spr = geared_teeth * (spr / teeth);
    let last = *tracked.rev_number.last()?;
    // Position in `tracked` of each numbered revolution.
    let mut position = vec![None; last + 1];
    for (i, &number) in tracked.rev_number.iter().enumerate() {
        position[number] = Some(i);
    }
    let mut out = AngleSignal {
        samples_per_rev: geared_spr,
        data: Vec::with_capacity(tracked.data.len()),
        rev_start_s: Vec::new(),
        rev_number: Vec::new(),
    };
    for j in 0.. {
        let (start, end) = (j * geared_spr, (j + 1) * geared_spr);
        if end > (last + 1) * spr {
            break;
        }
        let revs = start / spr..=(end - 1) / spr;
        let Some(first) = position[*revs.start()] else {
            continue;
        };
        if revs.clone().any(|number| position[number].is_none()) {
            continue;
        }
        let offset = start % spr;
        let from = first * spr + offset;
        out.data
            .extend_from_slice(&tracked.data[from..from + geared_spr]);
        let t = tracked.rev_start_s[first];
        out.rev_start_s.push(match offset {
            0 => t,
            _ => t + (offset as f64 / spr as f64) * (tracked.rev_start_s[first + 1] - t),
        });
        out.rev_number.push(j);
    }
    Some(out)
}

#[cfg(test)]
mod tests {

    /// The series of the window phase agree with libm's sin and cos to round-off over the
    /// whole fraction range, at the order tracker's half-width, the smallest that takes the
    /// series, and one below it.
    #[test]
    fn window_phase_series_equals_sin_cos() {
        for hf in [16.0, 8.0, 4.0] {
            for k in 0..=1000 {
                let f = k as f64 / 1000.0;
                let (s, c) = window_phase(f, hf);
                // Against libm at the same reduced argument, and at the unreduced one, whose
                // own rounding near π is 4·10⁻¹⁶.
                let g = PI * (1.0 - f) / hf;
                let (s0, c0) = if hf < 8.0 {
                    (PI * (f + hf - 1.0) / hf).sin_cos()
                } else {
                    (g.sin(), -g.cos())
                };
                assert!(
                    (s - s0).abs() < 2.3e-16 && (c - c0).abs() < 2.3e-16,
                    "{f}: {s} {s0}"
                );
                let (s1, c1) = (PI * (f + hf - 1.0) / hf).sin_cos();
                assert!(
                    (s - s1).abs() < 1e-15 && (c - c1).abs() < 1e-15,
                    "{f}: {s} {s1}"
                );
            }
        }
    }
    use super::*;

    /// Interpolating a sine at fractional positions: windowed sinc is flat to 0.1 % up to 0.35 fs.
    #[test]
    fn windowed_sinc_is_accurate_catmull_rom_attenuates() {
        let n = 400;
        for &f in &[0.05, 0.2, 0.35] {
            let x: Vec<f64> = (0..n).map(|i| (2.0 * PI * f * i as f64).sin()).collect();
            let ws = Interpolator::WindowedSinc { half_width: 16 };
            let mut max_err: f64 = 0.0;
            for k in 0..200 {
                let s = 100.0 + k as f64 * 0.987;
                let v = ws.eval(&x, s).unwrap();
                max_err = max_err.max((v - (2.0 * PI * f * s).sin()).abs());
            }
            assert!(max_err < 1e-3, "f = {f}: err {max_err}");
        }
        // Catmull-Rom at half-sample offset and 0.2 fs loses more than 1 %.
        let f = 0.2;
        let x: Vec<f64> = (0..50).map(|i| (2.0 * PI * f * i as f64).cos()).collect();
        let v = Interpolator::CatmullRom.eval(&x, 20.5).unwrap();
        let exact = (2.0 * PI * f * 20.5).cos();
        assert!((v - exact).abs() > 0.01 * exact.abs().max(0.1));
        // Out-of-support positions are refused, never extrapolated.
        assert!(Interpolator::WindowedSinc { half_width: 16 }
            .eval(&x, 2.0)
            .is_none());
        assert!(Interpolator::CatmullRom.eval(&x, 48.5).is_none());
    }

    /// The tabulated form equals the direct Blackman-sinc formula.
    #[test]
    fn windowed_sinc_taps_match_direct_formula() {
        let x: Vec<f64> = (0..64).map(|i| ((i * 37 % 11) as f64).sin()).collect();
        for h in [2usize, 3, 5, 16] {
            for &f in &[0.0, 1e-13, 0.25, 0.5, 0.999] {
                let i = 30;
                let hf = h as f64;
                let (mut acc, mut ws) = (0.0, 0.0);
                for (m, &xj) in x[i + 1 - h..=i + h].iter().enumerate() {
                    let d = f + hf - 1.0 - m as f64;
                    let u = PI * d / hf;
                    let w = (0.42 + 0.5 * u.cos() + 0.08 * (2.0 * u).cos()) * sinc(d);
                    acc += w * xj;
                    ws += w;
                }
                for got in [
                    SincTaps::new(h).eval(&x, i, f),
                    SincPoly::new(h).eval(&x, i, f),
                ] {
                    assert!(
                        (got - acc / ws).abs() < 1e-12,
                        "h {h} f {f}: {got} vs {}",
                        acc / ws
                    );
                }
            }
        }
    }

    /// The AVX builds of the kernels give the baseline builds' values bit for bit.
    #[test]
    fn windowed_sinc_avx_equals_baseline_bit_for_bit() {
        let x: Vec<f64> = (0..80).map(|i| (0.37 * i as f64).sin() + 0.1).collect();
        for h in [2usize, 5, 16] {
            let taps = SincTaps::new(h);
            let poly = SincPoly::new(h);
            for k in 0..50 {
                let f = 0.013 + 0.0197 * k as f64;
                assert_eq!(
                    taps.eval(&x, 40, f).to_bits(),
                    taps.eval_lanes(&x, 40, f).to_bits(),
                    "h {h} f {f}"
                );
                assert_eq!(
                    poly.eval(&x, 40, f).to_bits(),
                    poly.eval_lanes(&x, 40, f).to_bits(),
                    "h {h} f {f}"
                );
                // The node's half-width takes the fixed-size path: the general one agrees.
                let pos = f * POLY_CELLS as f64;
                let c = pos as usize;
                let quads = poly.taps / SINC_LANES;
                let cell = &poly.coef[c * (POLY_DEGREE + 1) * quads..][..(POLY_DEGREE + 1) * quads];
                let general = dot_any(
                    cell,
                    quads,
                    2.0 * (pos - c as f64) - 1.0,
                    &x[41 - h..=40 + h],
                );
                assert_eq!(
                    poly.eval_lanes(&x, 40, f).to_bits(),
                    general.to_bits(),
                    "h {h} f {f}"
                );
            }
        }
    }

    /// The polynomial table equals the former kernel (the tabulated exact formula) to
    /// round-off: on a dense grid of fractions (cell edges and their neighbours included), for
    /// the node's half-width and others, each tap's weight within 2·10⁻¹⁴ (the weights are at
    /// most 1; 2·10⁻¹³ for the 4-tap kernel, H = 2) and a value within 10⁻¹³ of the largest
    /// sample magnitude. A wrong coefficient, cell or degree misses this by orders of
    /// magnitude.
    #[test]
    fn polynomial_kernel_equals_former_kernel_to_round_off() {
        let x: Vec<f64> = (0..600)
            .map(|i| (0.37 * i as f64).sin() + 0.5 * (1.91 * i as f64).cos() + 0.1)
            .collect();
        let scale = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut worst_value = 0.0f64;
        for h in [2usize, 3, 5, 8, 16, 32] {
            let (poly, taps) = (SincPoly::new(h), SincTaps::new(h));
            let mut direct = vec![0.0; 2 * h];
            let nodes = POLY_DEGREE + 1;
            let mut worst_weight = 0.0f64;
            for k in 0..=4000 {
                let f = (k as f64 / 4000.0).clamp(2e-12, 1.0 - 2e-12);
                normalised_weights(h, f, &mut direct);
                let pos = f * POLY_CELLS as f64;
                let c = (pos as usize).min(POLY_CELLS - 1);
                let s = 2.0 * (pos - c as f64) - 1.0;
                for (m, &want) in direct.iter().enumerate() {
                    let got = (0..nodes).rev().fold(0.0, |acc, k| {
                        let at = (c * nodes + k) * poly.taps + m;
                        acc * s + poly.coef[at / SINC_LANES][at % SINC_LANES]
                    });
                    worst_weight = worst_weight.max((got - want).abs());
                }
                for i in [300usize, 301, 417] {
                    let (a, b) = (poly.eval(&x, i, f), taps.eval(&x, i, f));
                    worst_value = worst_value.max((a - b).abs() / scale);
                }
            }
            // Measured with degree 7 in 16 cells: 1.0·10⁻¹³ at H = 2, whose 4 weights'
            // normalisation Σw varies fastest, and 2–8·10⁻¹⁵ at H = 3 … 32 (4.8·10⁻¹⁵ at the
            // node's 16): the monomial form of the interpolant and the reference's own
            // division by Σw round at a few tens of ulp. Far below the 10⁻¹² of the
            // direct-formula test and the 10⁻³ flatness of the interpolator.
            let bound = if h == 2 { 2e-13 } else { 2e-14 };
            assert!(worst_weight < bound, "h {h}: weight error {worst_weight:e}");
        }
        assert!(worst_value < 1e-13, "value error {worst_value:e}");
    }

    /// Each tracked sample is the kernel's value at the angle model's time, bit for bit,
    /// whether it was interpolated in a group of [`GROUP`] or alone (an odd revolution leaves a
    /// remainder), for the node's kernel and others; a revolution whose kernel support leaves
    /// the record is dropped whole.
    #[test]
    fn tracked_samples_are_the_kernel_at_the_model_times() {
        use crate::diagnostics::tach::{validate_pulses, TachConfig};
        let fs = 5000.0;
        let x: Vec<f64> = (0..12_000)
            .map(|i| (0.0731 * i as f64).sin() + 0.3 * (0.41 * i as f64).cos())
            .collect();
        // The first pulse 0.5 ms (2.5 samples) in: its revolution's first samples need taps
        // before sample 0.
        let pulses: Vec<f64> = (0..55)
            .map(|k| 0.0005 + k as f64 / 25.0 * (1.0 - 0.002 * k as f64))
            .collect();
        let tach = validate_pulses(&pulses, &TachConfig::default()).unwrap();
        let t = tach.times_s();
        for (samples_per_rev, half_width) in [(203, 16), (200, 16), (203, 5)] {
            let cfg = OrderTrackConfig {
                samples_per_rev,
                interpolator: Interpolator::WindowedSinc { half_width },
                angle_model: AngleModel::Cubic,
            };
            let got = order_track(&x, fs, 0.0, &tach, &cfg).unwrap();
            let kernel = Kernel::of(&cfg.interpolator);
            let grid = RevolutionGrid::new(samples_per_rev);
            let mut want = Vec::new();
            let mut starts = Vec::new();
            let last = t.len() - 1;
            for k in 0..last {
                let (ma, mb) = (tangent(t, k, 0, last), tangent(t, k + 1, 0, last));
                let rev: Option<Vec<f64>> = grid
                    .basis
                    .iter()
                    .map(|b| kernel.eval(&x, hermite_time(t[k], t[k + 1], ma, mb, b) * fs))
                    .collect();
                if let Some(rev) = rev {
                    want.extend(rev);
                    starts.push(t[k]);
                }
            }
            assert_eq!(starts.len(), last - 1, "the first revolution is dropped");
            assert_eq!(got.rev_start_s, starts);
            assert_eq!(got.data.len(), want.len());
            assert!(
                got.data
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{samples_per_rev} {half_width}"
            );
        }
    }

    /// Channels tracked together equal each channel tracked alone, bit for bit, for the
    /// node's kernel (weights shared) and the others, across a tach gap; lengths must agree.
    #[test]
    fn channels_tracked_together_equal_each_alone() {
        use crate::diagnostics::tach::{validate_pulses, TachConfig};
        let fs = 5000.0;
        let n = 20_000;
        let xs: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                (0..n)
                    .map(|i| {
                        let t = i as f64 / fs;
                        (2.0 * PI * (310.0 + 40.0 * c as f64) * t).sin() + 0.1 * c as f64
                    })
                    .collect()
            })
            .collect();
        // 25 Hz with a speed ramp and one missing pulse (a gap).
        let mut pulses: Vec<f64> = (0..99)
            .map(|k| 0.01 + k as f64 / 25.0 * (1.0 - 0.001 * k as f64))
            .collect();
        pulses.remove(50);
        let tach = validate_pulses(&pulses, &TachConfig::default()).unwrap();
        let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
        for interpolator in [
            Interpolator::WindowedSinc { half_width: 16 },
            Interpolator::WindowedSinc { half_width: 5 },
            Interpolator::CatmullRom,
        ] {
            let cfg = OrderTrackConfig {
                samples_per_rev: 200,
                interpolator,
                angle_model: AngleModel::Cubic,
            };
            let together = order_track_channels(&refs, fs, 0.0, &tach, &cfg).unwrap();
            assert_eq!(together.len(), 3);
            for (x, got) in xs.iter().zip(&together) {
                let alone = order_track(x, fs, 0.0, &tach, &cfg).unwrap();
                assert_eq!(got.rev_start_s, alone.rev_start_s);
                assert!(
                    got.data
                        .iter()
                        .zip(&alone.data)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                        && got.data.len() == alone.data.len(),
                    "{interpolator:?}"
                );
            }
        }
        let short = &xs[1][..n - 1];
        let err = order_track_channels(
            &[&xs[0], short],
            fs,
            0.0,
            &tach,
            &OrderTrackConfig::default(),
        );
        assert!(err.is_err());
    }

    /// The geared shaft's revolutions cut from the tracked shaft's samples equal that shaft
    /// tracked with its own pulses, where both angle models give the same times: the shaft
    /// angle θ(t) of a constant acceleration (time quadratic in angle), which cubic Hermite
    /// reproduces exactly. A non-integer ratio (Z 32, geared 80: 2.5 revolutions) and a
    /// missing pulse, whose geared revolutions both ways lose.
    #[test]
    fn geared_revolutions_equal_the_geared_shaft_tracked() {
        use crate::diagnostics::tach::{validate_pulses, TachConfig};
        let (fs, n) = (6000.0, 60_000);
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                (2.0 * PI * 410.0 * t).sin() + 0.3 * (2.0 * PI * 1290.0 * t + 0.4).cos()
            })
            .collect();
        // θ in revolutions of the tracked shaft: 10 Hz speeding up by 4 % over the record.
        let time_at = |theta: f64| 0.004 + theta / 10.0 * (1.0 - 0.0005 * theta);
        let (teeth, geared_teeth, m) = (32usize, 80usize, 8usize);
        let ratio = geared_teeth as f64 / teeth as f64;
        // Tracked pulse 10 missing: revolutions 9 and 10 (θ 9 … 11) are lost, and with them the
        // geared pulse at θ = 10.
        let pulses: Vec<f64> = (0..90)
            .filter(|&k| k != 10)
            .map(|k| time_at(k as f64))
            .collect();
        let geared_pulses: Vec<f64> = (0..36)
            .map(|j| j as f64 * ratio)
            .filter(|&theta| theta != 10.0)
            .map(time_at)
            .collect();
        let tach = validate_pulses(&pulses, &TachConfig::default()).unwrap();
        let geared_tach = validate_pulses(&geared_pulses, &TachConfig::default()).unwrap();
        assert_eq!(tach.gaps().len(), 1);
        assert_eq!(geared_tach.gaps().len(), 1);
        let cfg = |spr| OrderTrackConfig {
            samples_per_rev: spr,
            ..OrderTrackConfig::default()
        };
        let tracked = order_track(&x, fs, 0.0, &tach, &cfg(teeth * m)).unwrap();
        assert_eq!(tracked.rev_number[8..10], [8, 11]);
        let own = order_track(&x, fs, 0.0, &geared_tach, &cfg(geared_teeth * m)).unwrap();
        let cut = geared_angle_signal(&tracked, teeth, geared_teeth).unwrap();
        assert_eq!(cut.samples_per_rev, own.samples_per_rev);
        assert_eq!(cut.n_revs(), own.n_revs());
        let kept: Vec<usize> = (0..35).filter(|j| !(3..=4).contains(j)).collect();
        assert_eq!(cut.rev_number, kept);
        // Start times linear within the tracked revolution, as the derived geared pulses are.
        for (&j, &start) in cut.rev_number.iter().zip(&cut.rev_start_s) {
            let theta = j as f64 * ratio;
            let (k, frac) = (theta.floor(), theta.fract());
            let linear = time_at(k) + frac * (time_at(k + 1.0) - time_at(k));
            assert!(
                (start - linear).abs() < 1e-12,
                "revolution {j} starts at {start}"
            );
        }
        let worst = cut
            .data
            .iter()
            .zip(&own.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // The two models' times agree to their rounding, a few ulp of 10 s (10⁻¹⁵ s), which
        // the signal's slope of up to 5·10³ per second turns into 10⁻¹¹.
        assert!(worst < 1e-10, "samples differ by {worst:e}");
        // Not a whole number of samples per mesh period: no cut.
        let odd = order_track(&x, fs, 0.0, &tach, &cfg(teeth * m + 1)).unwrap();
        assert!(geared_angle_signal(&odd, teeth, geared_teeth).is_none());
    }

    #[test]
    fn hermite_reproduces_quadratic_time() {
        // t(θ) = a θ + b θ² is reproduced exactly by central-difference Hermite (inside a run).
        let t: Vec<f64> = (0..6)
            .map(|k| 0.04 * k as f64 + 0.001 * (k * k) as f64)
            .collect();
        for k in 0..5 {
            let (ma, mb) = (tangent(&t, k, 0, 5), tangent(&t, k + 1, 0, 5));
            let u = 0.3;
            let th = k as f64 + u;
            let exact = 0.04 * th + 0.001 * th * th;
            let basis = hermite_basis(u);
            assert!((hermite_time(t[k], t[k + 1], ma, mb, &basis) - exact).abs() < 1e-14);
        }
    }
}

//! The crate's one FFT front end: a process-wide cache of plans and per-thread work buffers.
//!
//! Convention (unnormalised forward, normalised inverse):
//!
//! ```text
//! X_k = Σ_{n=0}^{N−1} x_n e^{−2πikn/N},      x_n = (1/N) Σ_{k=0}^{N−1} X_k e^{+2πikn/N}
//! ```
//!
//! so `inverse(forward(x)) = x`. A real input has a Hermitian spectrum `X_{N−k} = conj(X_k)`, so
//! only the bins `k = 0…⌊N/2⌋` carry information; [`forward_real_half`] computes just those with
//! `realfft` (about half the work and memory of a complex FFT of the same length).
//!
//! Planning an FFT (factorising `N`, building twiddle tables, picking SIMD kernels) costs far more
//! than one transform of a few thousand points, so plans are made once per length and direction
//! and shared: [`real_forward_plan`] and [`complex_plan`] hand out `Arc`s from one
//! `Mutex`-guarded planner pair (the planners themselves keep a map length → plan). The mutex is
//! held only while looking a plan up, never while transforming. Scratch and copy buffers are
//! `thread_local!`, so repeated transforms on one thread do not allocate once the lengths have
//! settled, and threads (rayon workers) never contend for them.

use realfft::{RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftDirection, FftPlanner};
use std::cell::RefCell;
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};

/// The shared planners: `realfft` for real input, `rustfft` for complex input, and the plans
/// they hold (by kind and length).
struct Planners {
    real: RealFftPlanner<f64>,
    complex: FftPlanner<f64>,
    planned: std::collections::HashSet<(PlanKind, usize)>,
}

/// What a cached plan transforms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum PlanKind {
    Real,
    Complex(bool),
}

/// Most plans kept at once. Lengths that never repeat (an order-tracked window's length follows
/// the speed, so under varying operation each window has its own) would otherwise grow the
/// planners' maps, and the process, without bound: 0.5 MiB per second per asset under wind
/// before this limit. Past it the planners start afresh: a plan of the same length is made
/// again and transforms exactly as before.
pub const MAX_CACHED_PLANS: usize = 64;

/// Most points (the sum of the cached plans' lengths) kept at once, the other bound of the
/// cache: a plan's tables grow with its length (16 B a point and more), so 2²² points bound
/// it to about a hundred MiB, with room for every length a constant-speed node uses.
pub const MAX_CACHED_PLAN_POINTS: usize = 1 << 22;

impl Planners {
    fn new() -> Self {
        Planners {
            real: RealFftPlanner::new(),
            complex: FftPlanner::new(),
            planned: std::collections::HashSet::new(),
        }
    }

    /// Notes that a plan of `kind` and `n` is asked for, forgetting every plan first when a new
    /// one would pass [`MAX_CACHED_PLANS`] or [`MAX_CACHED_PLAN_POINTS`] (plans already handed
    /// out live on in their `Arc`s).
    fn note(&mut self, kind: PlanKind, n: usize) {
        if self.planned.contains(&(kind, n)) {
            return;
        }
        let points: usize = self.planned.iter().map(|(_, len)| len).sum();
        if self.planned.len() >= MAX_CACHED_PLANS || points + n > MAX_CACHED_PLAN_POINTS {
            *self = Planners::new();
        }
        self.planned.insert((kind, n));
    }
}

/// Locks the process-wide planners. A panic in another thread while it held the lock cannot
/// leave a planner half-updated in a way that matters (at worst a plan is missing from its map
/// and is made again), so a poisoned lock is simply taken over.
fn planners() -> MutexGuard<'static, Planners> {
    static PLANNERS: OnceLock<Mutex<Planners>> = OnceLock::new();
    PLANNERS
        .get_or_init(|| Mutex::new(Planners::new()))
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
}

/// The cached real-to-complex plan of length `n` (input `n` reals, output `⌊n/2⌋ + 1` bins).
/// Calls with the same `n` return the same `Arc` while it is cached (see
/// [`MAX_CACHED_PLANS`]).
pub fn real_forward_plan(n: usize) -> Arc<dyn RealToComplex<f64>> {
    let mut p = planners();
    p.note(PlanKind::Real, n);
    p.real.plan_fft_forward(n)
}

/// The cached complex plan of length `n` in `direction` (rustfft's unnormalised transform in
/// both directions). Calls with the same `n` and direction return the same `Arc` while it is
/// cached (see [`MAX_CACHED_PLANS`]).
pub fn complex_plan(n: usize, direction: FftDirection) -> Arc<dyn Fft<f64>> {
    let mut p = planners();
    p.note(PlanKind::Complex(direction == FftDirection::Forward), n);
    p.complex.plan_fft(n, direction)
}

/// Plans cached now.
#[cfg(test)]
fn cached_plans() -> usize {
    planners().planned.len()
}

/// Points of the plans cached now.
#[cfg(test)]
fn cached_points() -> usize {
    planners().planned.iter().map(|(_, n)| n).sum()
}

/// Whether n has no prime factor above 5 (a length rustfft transforms by its fast mixed-radix
/// algorithms; other lengths take Bluestein's, several times slower, and each its own plan).
pub fn is_five_smooth(mut n: usize) -> bool {
    if n == 0 {
        return false;
    }
    for p in [2, 3, 5] {
        while n % p == 0 {
            n /= p;
        }
    }
    n == 1
}

/// The smallest 5-smooth number ≥ n (n ≥ 1): an FFT length at least n that transforms fast.
pub fn five_smooth_at_least(n: usize) -> usize {
    (n.max(1)..).find(|&k| is_five_smooth(k)).unwrap_or(n)
}

thread_local! {
    /// Copy of the real input (`realfft` overwrites its input).
    static REAL_INPUT: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    /// Scratch of the transforms, grown to the largest length seen on this thread.
    static SCRATCH: RefCell<Vec<Complex<f64>>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's scratch buffer resized to `len`.
fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [Complex<f64>]) -> R) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < len {
            s.resize(len, Complex::new(0.0, 0.0));
        }
        f(&mut s[..len])
    })
}

/// Bins `X_k`, `k = 0…⌊N/2⌋`, of the real signal `x` (length `N`) into `out` (resized; its
/// allocation is reused). `x` is left untouched; an empty `x` gives an empty `out`.
pub fn forward_real_half(x: &[f64], out: &mut Vec<Complex<f64>>) {
    out.clear();
    if x.is_empty() {
        return;
    }
    let plan = real_forward_plan(x.len());
    out.resize(x.len() / 2 + 1, Complex::new(0.0, 0.0));
    REAL_INPUT.with(|input| {
        let mut input = input.borrow_mut();
        input.clear();
        input.extend_from_slice(x);
        real_forward_in_place(plan.as_ref(), &mut input, out);
    });
}

/// Runs a real-to-complex plan on buffers the caller sized from that plan (`input.len() =
/// plan.len()`, `output.len() = plan.len()/2 + 1`), with this thread's scratch; `input` is
/// overwritten.
pub fn real_forward_in_place(
    plan: &dyn RealToComplex<f64>,
    input: &mut [f64],
    output: &mut [Complex<f64>],
) {
    with_scratch(plan.get_scratch_len(), |scratch| {
        // realfft only fails on mismatched buffer lengths, which the callers exclude by sizing
        // every buffer from the plan; nothing is written in that case, so the check is a debug
        // assertion rather than an error path.
        let done = plan.process_with_scratch(input, output, scratch);
        debug_assert!(done.is_ok(), "buffers not sized from the plan: {done:?}");
    });
}

/// The full spectrum `X_k`, `k = 0…N−1`, of the real signal `x`: the half spectrum from
/// [`forward_real_half`], mirrored by `X_{N−k} = conj(X_k)`.
pub fn forward_real(x: &[f64]) -> Vec<Complex<f64>> {
    let n = x.len();
    let mut spec = Vec::with_capacity(n);
    forward_real_half(x, &mut spec);
    // Bins ⌊N/2⌋+1 … N−1 are the mirrors of ⌈N/2⌉−1 … 1.
    let mirrored: Vec<Complex<f64>> = (n / 2 + 1..n).map(|k| spec[n - k].conj()).collect();
    spec.extend(mirrored);
    spec
}

/// Forward complex DFT `X_k = Σ x_n e^{−2πikn/N}` in place.
pub fn forward_in_place(buf: &mut [Complex<f64>]) {
    complex_in_place(buf, FftDirection::Forward);
}

/// Inverse complex DFT `x_n = (1/N) Σ X_k e^{+2πikn/N}` in place (the `1/N` is applied here).
pub fn inverse_in_place(buf: &mut [Complex<f64>]) {
    complex_in_place(buf, FftDirection::Inverse);
    let inv = 1.0 / buf.len().max(1) as f64;
    buf.iter_mut().for_each(|c| *c *= inv);
}

/// Real part of the inverse DFT (÷N) of `spec`; consumes the buffer. For a Hermitian `spec` the
/// imaginary part is round-off. The complex transform is kept (rather than a complex-to-real one)
/// because callers may pass spectra that are not exactly Hermitian (e.g. a non-zero imaginary
/// Nyquist bin), whose real part a complex-to-real transform would not reproduce.
pub fn inverse_real(mut spec: Vec<Complex<f64>>) -> Vec<f64> {
    inverse_in_place(&mut spec);
    spec.into_iter().map(|c| c.re).collect()
}

fn complex_in_place(buf: &mut [Complex<f64>], direction: FftDirection) {
    if buf.is_empty() {
        return;
    }
    let plan = complex_plan(buf.len(), direction);
    with_scratch(plan.get_inplace_scratch_len(), |scratch| {
        plan.process_with_scratch(buf, scratch)
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The former path: a fresh complex plan of a zero-imaginary copy.
    fn complex_reference(x: &[f64]) -> Vec<Complex<f64>> {
        let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
        FftPlanner::new()
            .plan_fft_forward(x.len())
            .process(&mut buf);
        buf
    }

    #[test]
    fn real_path_equals_complex_path_odd_and_even() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(14);
        for n in [1usize, 2, 3, 1000, 1001, 4096, 4099, 51_200] {
            let x: Vec<f64> = (0..n).map(|_| rng.gen::<f64>() - 0.5).collect();
            let reference = complex_reference(&x);
            let full = forward_real(&x);
            assert_eq!(full.len(), n);
            // Relative to the spectrum's scale: round-off of an FFT grows with ‖x‖, not with the
            // size of the individual bin.
            let scale = reference.iter().map(|c| c.norm()).fold(0.0, f64::max);
            for (k, (a, b)) in full.iter().zip(&reference).enumerate() {
                assert!((a - b).norm() <= 1e-12 * scale, "n {n} bin {k}: {a} vs {b}");
            }
            let mut half = Vec::new();
            forward_real_half(&x, &mut half);
            assert_eq!(half.len(), n / 2 + 1);
            assert!(half.iter().zip(&full).all(|(a, b)| a == b));
        }
    }

    /// The two tests that watch the process-wide cache, one at a time (one of them resets it).
    static CACHE_WATCH: Mutex<()> = Mutex::new(());

    #[test]
    fn plans_are_shared_per_length() {
        let _one = CACHE_WATCH.lock().unwrap_or_else(PoisonError::into_inner);
        let a = real_forward_plan(1234);
        let b = real_forward_plan(1234);
        assert!(Arc::ptr_eq(&a, &b));
        assert!(!Arc::ptr_eq(&a, &real_forward_plan(1235)));
        let c = complex_plan(777, FftDirection::Forward);
        assert!(Arc::ptr_eq(&c, &complex_plan(777, FftDirection::Forward)));
        assert!(!Arc::ptr_eq(&c, &complex_plan(777, FftDirection::Inverse)));
        // Shared across threads too: the cache is process-wide, not per thread.
        let d = std::thread::spawn(|| real_forward_plan(1234))
            .join()
            .expect("thread");
        assert!(Arc::ptr_eq(&a, &d));
    }

    #[test]
    fn inverse_undoes_forward() {
        let x: Vec<f64> = (0..37).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
        let back = inverse_real(forward_real(&x));
        for (a, b) in back.iter().zip(&x) {
            assert!((a - b).abs() < 1e-12);
        }
        let mut empty: Vec<Complex<f64>> = Vec::new();
        inverse_in_place(&mut empty);
        assert!(forward_real(&[]).is_empty());
    }

    #[test]
    fn lengths_that_never_repeat_do_not_grow_the_plan_cache() {
        let _one = CACHE_WATCH.lock().unwrap_or_else(PoisonError::into_inner);
        let x: Vec<f64> = (0..1000).map(|k| (0.37 * k as f64).sin()).collect();
        let mut before = Vec::new();
        forward_real_half(&x, &mut before);
        // Other tests plan too (the cache is process-wide): the bound is what is checked.
        for n in 2000..2000 + 3 * MAX_CACHED_PLANS {
            let plan = real_forward_plan(n);
            assert_eq!(plan.len(), n);
            assert!(cached_plans() <= MAX_CACHED_PLANS);
        }
        // Long plans: bounded by their points.
        for k in 0..12 {
            let n = 400_000 + 2 * k;
            assert_eq!(real_forward_plan(n).len(), n);
            assert!(cached_points() <= MAX_CACHED_PLAN_POINTS);
        }
        let mut after = Vec::new();
        forward_real_half(&x, &mut after);
        assert_eq!(
            before, after,
            "a plan made again transforms exactly as before"
        );
    }
}

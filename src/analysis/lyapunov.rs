//! Lyapunov exponent estimators (Benettin's method with QR re-orthonormalisation).
//!
//! A set of `K` tangent vectors `V = [δx_1 … δx_K]` is evolved with the linearised
//! dynamics (`δx_{n+1} = J(x_n) δx_n` for maps, `δẋ = J(t, x) δx` for flows) and
//! periodically re-orthonormalised, `V = Q R`.  The `i`-th exponent is the time
//! average of the logarithmic stretch of the `i`-th Gram–Schmidt direction,
//!
//! ```text
//! λ_i = lim_{T→∞} (1/T) Σ_m ln |R_ii^{(m)}|
//! ```
//!
//! References: G. Benettin, L. Galgani, A. Giorgilli, J.-M. Strelcyn, "Lyapunov
//! characteristic exponents for smooth dynamical systems and for Hamiltonian
//! systems; a method for computing all of them", Meccanica 15 (1980) 9–30;
//! A. Wolf, J. B. Swift, H. L. Swinney, J. A. Vastano, "Determining Lyapunov
//! exponents from a time series", Physica D 16 (1985) 285–317.
//!
//! States are `nalgebra::SVector<f64, N>` and tangent bases `SMatrix<f64, N, K>`,
//! so the per-step loops run entirely on the stack (no heap allocation).

use nalgebra::{Dim, Matrix, RawStorageMut, SMatrix, SVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors reported by the Lyapunov estimators.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LyapunovError {
    /// The number of tangent vectors must satisfy `1 ≤ k ≤ n`.
    #[error("number of tangent vectors k = {k} must lie in 1..={n}")]
    InvalidTangentCount {
        /// Requested number of tangent vectors.
        k: usize,
        /// State dimension.
        n: usize,
    },
    /// No averaging iterations/steps were requested.
    #[error("the number of averaging iterations/steps must be positive")]
    ZeroIterations,
    /// The integration time step is not finite and positive.
    #[error("time step must be finite and positive, got {0}")]
    InvalidTimeStep(f64),
    /// The renormalisation interval is zero.
    #[error("renormalisation interval must be at least one step")]
    ZeroRenormInterval,
    /// The trajectory or a tangent vector became NaN/∞ (divergence or bad model).
    #[error("trajectory or tangent vectors became non-finite at step {0}")]
    NonFinite(usize),
    /// A tangent vector collapsed onto the span of the previous ones (zero norm).
    #[error("tangent vector {0} became linearly dependent on the previous ones")]
    DegenerateTangent(usize),
    /// The output slice of [`orthonormalise_columns_into`] has the wrong length.
    #[error("log_r has length {got}, expected the number of columns {expected}")]
    LengthMismatch {
        /// Length that was supplied.
        got: usize,
        /// Number of matrix columns.
        expected: usize,
    },
}

/// Running time average of logarithmic stretch factors,
/// `λ = (Σ_m ln g_m) / (Σ_m Δt_m)` (Benettin et al. 1980, eq. for the
/// "characteristic exponent of order 1" along one Gram–Schmidt direction).
///
/// Reusable by any model that propagates its own tangent vectors: after each
/// re-orthonormalisation call [`LyapunovAccumulator::add`] with `ln |R_ii|` and the
/// time elapsed since the previous one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LyapunovAccumulator {
    sum_log: f64,
    elapsed: f64,
}

impl LyapunovAccumulator {
    /// An empty accumulator (no stretch, no elapsed time).
    pub const fn new() -> Self {
        Self {
            sum_log: 0.0,
            elapsed: 0.0,
        }
    }

    /// Adds one renormalisation period: `log_growth = ln(‖δx_after‖/‖δx_before‖)`
    /// accumulated over a duration `dt` (iterations for maps, time for flows).
    pub fn add(&mut self, log_growth: f64, dt: f64) {
        self.sum_log += log_growth;
        self.elapsed += dt;
    }

    /// Current estimate `Σ ln g / Σ Δt`; `NaN` while no time has been accumulated.
    pub fn exponent(&self) -> f64 {
        if self.elapsed > 0.0 {
            self.sum_log / self.elapsed
        } else {
            f64::NAN
        }
    }

    /// Total accumulated logarithmic stretch `Σ ln g`.
    pub fn sum_log(&self) -> f64 {
        self.sum_log
    }

    /// Total accumulated averaging time `Σ Δt`.
    pub fn elapsed(&self) -> f64 {
        self.elapsed
    }

    /// Forgets everything accumulated so far (e.g. at the end of a transient).
    pub fn reset(&mut self) {
        *self = Self::new();
    }
}

/// In-place QR re-orthonormalisation of the columns of `m` by modified
/// Gram–Schmidt with one re-orthogonalisation pass ("twice is enough", Giraud
/// et al. 2005), writing `ln R_jj = ln ‖v_j − Σ_{i<j} (q_i·v_j) q_i‖` into `log_r`.
///
/// The second pass matters when the tangent vectors have become nearly parallel
/// (long renormalisation intervals, strongly dissipative systems): classical
/// single-pass Gram–Schmidt then loses orthogonality and the smaller exponents.
/// Works for any nalgebra storage (static or dynamic); allocation-free.
pub fn orthonormalise_columns_into<R, C, S>(
    m: &mut Matrix<f64, R, C, S>,
    log_r: &mut [f64],
) -> Result<(), LyapunovError>
where
    R: Dim,
    C: Dim,
    S: RawStorageMut<f64, R, C>,
{
    let (rows, cols) = m.shape();
    if log_r.len() != cols {
        return Err(LyapunovError::LengthMismatch {
            got: log_r.len(),
            expected: cols,
        });
    }
    for j in 0..cols {
        let original = column_norm(m, j);
        for _pass in 0..2 {
            for i in 0..j {
                let proj: f64 = (0..rows).map(|r| m[(r, i)] * m[(r, j)]).sum();
                for r in 0..rows {
                    let qi = m[(r, i)];
                    m[(r, j)] -= proj * qi;
                }
            }
        }
        let norm = column_norm(m, j);
        // A residual at round-off level carries no direction information: the
        // vectors have collapsed (renormalise more often if this happens).
        if !(norm.is_finite() && norm > DEGENERACY_RATIO * original) {
            return Err(LyapunovError::DegenerateTangent(j));
        }
        for r in 0..rows {
            m[(r, j)] /= norm;
        }
        log_r[j] = norm.ln();
    }
    Ok(())
}

/// Residual/original norm ratio below which a Gram–Schmidt column is considered
/// linearly dependent on the previous ones (a few thousand ulps).
const DEGENERACY_RATIO: f64 = 1e-12;

fn column_norm<R, C, S>(m: &Matrix<f64, R, C, S>, j: usize) -> f64
where
    R: Dim,
    C: Dim,
    S: RawStorageMut<f64, R, C>,
{
    (0..m.nrows())
        .map(|r| m[(r, j)] * m[(r, j)])
        .sum::<f64>()
        .sqrt()
}

/// Const-generic convenience wrapper of [`orthonormalise_columns_into`]:
/// orthonormalises the `K` columns of an `N×K` tangent basis in place and returns
/// `[ln R_11, …, ln R_KK]` (Benettin et al. 1980).
pub fn orthonormalise_columns<const N: usize, const K: usize>(
    m: &mut SMatrix<f64, N, K>,
) -> Result<[f64; K], LyapunovError> {
    let mut log_r = [0.0; K];
    orthonormalise_columns_into(m, &mut log_r)?;
    Ok(log_r)
}

/// [`orthonormalise_columns`] for tangent vectors stored as plain arrays
/// (`vectors[j]` is the `j`-th tangent vector, e.g. a model's `[f64; N]` state type);
/// returns `ln R_jj`. Works on a stack copy, allocation-free.
pub fn orthonormalise_vectors<const N: usize, const K: usize>(
    vectors: &mut [[f64; N]; K],
) -> Result<[f64; K], LyapunovError> {
    let mut m = SMatrix::<f64, N, K>::from_fn(|r, c| vectors[c][r]);
    let log_r = orthonormalise_columns(&mut m)?;
    for (j, v) in vectors.iter_mut().enumerate() {
        for (r, value) in v.iter_mut().enumerate() {
            *value = m[(r, j)];
        }
    }
    Ok(log_r)
}

/// Lyapunov spectrum of a map `x_{n+1} = step(x_n)` with Jacobian `jacobian(x_n)`
/// (Benettin et al. 1980): the tangent basis is propagated as `V ← J(x_n) V` and
/// re-orthonormalised every iteration, and
/// `λ_i = (1/n_iter) Σ_n ln |R_ii^{(n)}|` (exponents per iteration).
///
/// The first `n_transient` iterations evolve state and tangent basis but are not
/// averaged, so both the orbit and the Gram–Schmidt directions settle. `K` (the
/// number of exponents) is a const parameter, `1 ≤ K ≤ N`. The result is sorted
/// in descending order.
pub fn map_lyapunov_spectrum<const N: usize, const K: usize, F, J>(
    mut step: F,
    mut jacobian: J,
    x0: SVector<f64, N>,
    n_transient: usize,
    n_iter: usize,
) -> Result<[f64; K], LyapunovError>
where
    F: FnMut(&SVector<f64, N>) -> SVector<f64, N>,
    J: FnMut(&SVector<f64, N>) -> SMatrix<f64, N, N>,
{
    check_tangent_count(N, K)?;
    if n_iter == 0 {
        return Err(LyapunovError::ZeroIterations);
    }
    let mut x = x0;
    let mut basis = SMatrix::<f64, N, K>::identity();
    let mut acc = [LyapunovAccumulator::new(); K];
    for i in 0..n_transient + n_iter {
        // The Jacobian is evaluated at x_n, *before* the step (chain rule).
        basis = jacobian(&x) * basis;
        x = step(&x);
        if !(all_finite(x.as_slice()) && all_finite(basis.as_slice())) {
            return Err(LyapunovError::NonFinite(i));
        }
        let log_r = orthonormalise_columns(&mut basis)?;
        if i >= n_transient {
            accumulate(&mut acc, &log_r, 1.0);
        }
    }
    Ok(sorted_exponents(&acc))
}

/// Settings of [`flow_lyapunov_spectrum`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlowLyapunovOptions {
    /// Fixed RK4 step `h`.
    pub dt: f64,
    /// Initial time (matters for non-autonomous systems such as a time-varying mesh).
    pub t0: f64,
    /// Steps discarded before averaging (orbit and tangent directions settle).
    pub n_transient_steps: usize,
    /// Steps over which the exponents are averaged; averaging time `n_steps·dt`.
    pub n_steps: usize,
    /// Re-orthonormalise every this many steps (1 = every step).
    pub renorm_every: usize,
}

impl Default for FlowLyapunovOptions {
    fn default() -> Self {
        Self {
            dt: 0.01,
            t0: 0.0,
            n_transient_steps: 10_000,
            n_steps: 100_000,
            renorm_every: 1,
        }
    }
}

/// One classical RK4 step of the augmented system `ẋ = f(t, x)`, `V̇ = J(t, x) V`,
/// advancing `x` and the tangent basis `V` from `t` to `t + dt`.
///
/// The tangent equation is integrated with the *same* RK4 stages as the state
/// (the Jacobian is evaluated at each stage state `x + c_s h k_{s-1}`), so `V` is
/// the exact derivative of the discrete RK4 map; this keeps e.g. the volume
/// contraction `Σ λ_i = ⟨tr J⟩` consistent to the integrator's accuracy.
pub fn rk4_tangent_step<const N: usize, const K: usize, F, J>(
    rhs: &mut F,
    jacobian: &mut J,
    t: f64,
    dt: f64,
    x: &mut SVector<f64, N>,
    basis: &mut SMatrix<f64, N, K>,
) where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    J: FnMut(f64, &SVector<f64, N>) -> SMatrix<f64, N, N>,
{
    let h2 = 0.5 * dt;
    let (x1, v1) = (*x, *basis);
    let k1x = rhs(t, &x1);
    let k1v = jacobian(t, &x1) * v1;
    let x2 = x1 + k1x * h2;
    let v2 = v1 + k1v * h2;
    let k2x = rhs(t + h2, &x2);
    let k2v = jacobian(t + h2, &x2) * v2;
    let x3 = x1 + k2x * h2;
    let v3 = v1 + k2v * h2;
    let k3x = rhs(t + h2, &x3);
    let k3v = jacobian(t + h2, &x3) * v3;
    let x4 = x1 + k3x * dt;
    let v4 = v1 + k3v * dt;
    let k4x = rhs(t + dt, &x4);
    let k4v = jacobian(t + dt, &x4) * v4;
    let w = dt / 6.0;
    *x = x1 + (k1x + (k2x + k3x) * 2.0 + k4x) * w;
    *basis = v1 + (k1v + (k2v + k3v) * 2.0 + k4v) * w;
}

/// Lyapunov spectrum of a flow `ẋ = f(t, x)` with Jacobian `J(t, x) = ∂f/∂x`
/// (Benettin et al. 1980; Wolf et al. 1985): the augmented system is advanced with
/// [`rk4_tangent_step`], the basis is QR re-orthonormalised every
/// `renorm_every` steps, and `λ_i = (1/T) Σ_m ln |R_ii^{(m)}|` with
/// `T = n_steps·dt` (exponents per unit time), sorted descending.
pub fn flow_lyapunov_spectrum<const N: usize, const K: usize, F, J>(
    mut rhs: F,
    mut jacobian: J,
    x0: SVector<f64, N>,
    opts: &FlowLyapunovOptions,
) -> Result<[f64; K], LyapunovError>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    J: FnMut(f64, &SVector<f64, N>) -> SMatrix<f64, N, N>,
{
    validate_flow_options(N, K, opts)?;
    let total = opts.n_transient_steps + opts.n_steps;
    let mut x = x0;
    let mut basis = SMatrix::<f64, N, K>::identity();
    let mut acc = [LyapunovAccumulator::new(); K];
    let mut since_renorm = 0usize;
    for i in 0..total {
        // t from the step index, not by repeated addition, to avoid drift.
        let t = opts.t0 + i as f64 * opts.dt;
        rk4_tangent_step(&mut rhs, &mut jacobian, t, opts.dt, &mut x, &mut basis);
        if !(all_finite(x.as_slice()) && all_finite(basis.as_slice())) {
            return Err(LyapunovError::NonFinite(i));
        }
        since_renorm += 1;
        // Force a renormalisation at the end of the transient so that no
        // averaging period straddles it, and at the very end.
        let end_of_transient = i + 1 == opts.n_transient_steps;
        if since_renorm == opts.renorm_every || end_of_transient || i + 1 == total {
            let log_r = orthonormalise_columns(&mut basis)?;
            if i >= opts.n_transient_steps {
                accumulate(&mut acc, &log_r, since_renorm as f64 * opts.dt);
            }
            since_renorm = 0;
        }
    }
    Ok(sorted_exponents(&acc))
}

fn validate_flow_options(
    n: usize,
    k: usize,
    opts: &FlowLyapunovOptions,
) -> Result<(), LyapunovError> {
    check_tangent_count(n, k)?;
    if !(opts.dt.is_finite() && opts.dt > 0.0) {
        return Err(LyapunovError::InvalidTimeStep(opts.dt));
    }
    if opts.n_steps == 0 {
        return Err(LyapunovError::ZeroIterations);
    }
    if opts.renorm_every == 0 {
        return Err(LyapunovError::ZeroRenormInterval);
    }
    Ok(())
}

fn check_tangent_count(n: usize, k: usize) -> Result<(), LyapunovError> {
    if k == 0 || k > n {
        return Err(LyapunovError::InvalidTangentCount { k, n });
    }
    Ok(())
}

fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn accumulate<const K: usize>(acc: &mut [LyapunovAccumulator; K], log_r: &[f64; K], dt: f64) {
    for (a, &l) in acc.iter_mut().zip(log_r) {
        a.add(l, dt);
    }
}

/// Exponents in descending order: Gram–Schmidt ordering is only asymptotically
/// sorted, finite-time estimates of nearly equal exponents may swap.
fn sorted_exponents<const K: usize>(acc: &[LyapunovAccumulator; K]) -> [f64; K] {
    let mut out = acc.map(|a| a.exponent());
    out.sort_by(|a, b| b.total_cmp(a));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix3, Vector1, Vector2, Vector3};

    #[test]
    fn logistic_map_r4_is_ln2() {
        let lam: [f64; 1] = map_lyapunov_spectrum(
            |x: &Vector1<f64>| Vector1::new(4.0 * x[0] * (1.0 - x[0])),
            |x: &Vector1<f64>| SMatrix::<f64, 1, 1>::new(4.0 - 8.0 * x[0]),
            Vector1::new(0.3),
            1_000,
            200_000,
        )
        .expect("logistic map");
        println!("logistic r=4: λ = {:.6} (ln 2 = {:.6})", lam[0], 2f64.ln());
        assert!((lam[0] - 2f64.ln()).abs() < 0.01, "λ = {}", lam[0]);
    }

    fn henon_spectrum() -> [f64; 2] {
        let (a, b) = (1.4, 0.3);
        map_lyapunov_spectrum(
            |x: &Vector2<f64>| Vector2::new(1.0 - a * x[0] * x[0] + x[1], b * x[0]),
            |x: &Vector2<f64>| Matrix2::new(-2.0 * a * x[0], 1.0, b, 0.0),
            Vector2::new(0.1, 0.1),
            1_000,
            200_000,
        )
        .expect("Hénon map")
    }

    #[test]
    fn henon_map_spectrum() {
        let lam = henon_spectrum();
        let sum = lam[0] + lam[1];
        println!("Hénon: λ = {lam:?}, sum − ln 0.3 = {:e}", sum - 0.3f64.ln());
        assert!((lam[0] - 0.42).abs() < 0.01, "λ1 = {}", lam[0]);
        // |det J| = b for every x, so Σλ = ln b up to rounding.
        assert!((sum - 0.3f64.ln()).abs() < 1e-10);
    }

    const LORENZ: (f64, f64, f64) = (10.0, 28.0, 8.0 / 3.0);

    fn lorenz(dt: f64, n_steps: usize, renorm_every: usize) -> [f64; 3] {
        let (s, r, b) = LORENZ;
        let rhs = |_t: f64, x: &Vector3<f64>| {
            Vector3::new(
                s * (x[1] - x[0]),
                x[0] * (r - x[2]) - x[1],
                x[0] * x[1] - b * x[2],
            )
        };
        let jac = |_t: f64, x: &Vector3<f64>| {
            Matrix3::new(-s, s, 0.0, r - x[2], -1.0, -x[0], x[1], x[0], -b)
        };
        let opts = FlowLyapunovOptions {
            dt,
            t0: 0.0,
            n_transient_steps: (20.0 / dt) as usize,
            n_steps,
            renorm_every,
        };
        flow_lyapunov_spectrum(rhs, jac, Vector3::new(1.0, 1.0, 1.0), &opts).expect("Lorenz")
    }

    /// Error of Σλ against the exact volume contraction tr J = −(σ + 1 + β).
    fn lorenz_sum_error(lam: &[f64; 3]) -> f64 {
        let (s, _, b) = LORENZ;
        lam.iter().sum::<f64>() + (s + 1.0 + b)
    }

    #[test]
    fn lorenz_flow_spectrum() {
        let lam = lorenz(0.01, 500_000, 10);
        let err = lorenz_sum_error(&lam);
        println!("Lorenz dt=0.01, T=5000: λ = {lam:?}, Σλ error = {err:e}");
        assert!((lam[0] - 0.906).abs() < 0.03, "λ1 = {}", lam[0]);
        assert!(lam[1].abs() < 0.01, "λ2 = {}", lam[1]);
        // RK4 truncation of the tangent map (local eigenvalues ≈ −20, so
        // (hμ)⁵/120 per step) limits Σλ to ~1e-4 at dt = 0.01.
        assert!(err.abs() < 3e-4, "Σλ error = {err}");
    }

    #[test]
    fn lorenz_volume_contraction_converges_at_fourth_order() {
        // tr J is constant, so Σλ is exact up to integrator error on any orbit
        // segment: halving dt must shrink the error ~16× (RK4).
        let coarse = lorenz_sum_error(&lorenz(0.005, 20_000, 10));
        let fine = lorenz_sum_error(&lorenz(0.0025, 40_000, 10));
        println!(
            "Lorenz Σλ error: dt=0.005 {coarse:e}, dt=0.0025 {fine:e}, ratio {:.2}",
            coarse / fine
        );
        assert!(fine.abs() < 1e-6, "{fine}");
        assert!(
            (coarse / fine - 16.0).abs() < 4.0,
            "ratio {}",
            coarse / fine
        );
    }

    #[test]
    fn largest_exponent_only_matches_full_spectrum() {
        let (a, b) = (1.4, 0.3);
        let lam1: [f64; 1] = map_lyapunov_spectrum(
            |x: &Vector2<f64>| Vector2::new(1.0 - a * x[0] * x[0] + x[1], b * x[0]),
            |x: &Vector2<f64>| Matrix2::new(-2.0 * a * x[0], 1.0, b, 0.0),
            Vector2::new(0.1, 0.1),
            1_000,
            200_000,
        )
        .expect("Hénon map");
        assert!((lam1[0] - henon_spectrum()[0]).abs() < 1e-9);
    }

    #[test]
    fn orthonormalise_returns_log_diag_r() {
        let mut m = Matrix2::new(3.0, 1.0, 4.0, 2.0); // columns (3,4) and (1,2)
        let log_r = orthonormalise_columns(&mut m).expect("independent columns");
        assert!((log_r[0] - 5f64.ln()).abs() < 1e-14);
        // |det| = |R11 R22| = |3·2 − 1·4| = 2.
        assert!((log_r[0] + log_r[1] - 2f64.ln()).abs() < 1e-14);
        assert!((m.transpose() * m - Matrix2::identity()).norm() < 1e-14);
    }

    #[test]
    fn array_vectors_match_matrix_version() {
        let mut vs = [[3.0, 4.0, 0.0], [1.0, 2.0, 2.0]];
        let mut m = SMatrix::<f64, 3, 2>::from_fn(|r, c| vs[c][r]);
        let a = orthonormalise_vectors(&mut vs).expect("independent");
        let b = orthonormalise_columns(&mut m).expect("independent");
        assert_eq!(a, b);
        assert!((0..3).all(|r| vs[1][r] == m[(r, 1)]));
    }

    #[test]
    fn degenerate_and_invalid_inputs_are_errors() {
        let mut m = Matrix2::new(1.0, 2.0, 1.0, 2.0);
        assert_eq!(
            orthonormalise_columns(&mut m),
            Err(LyapunovError::DegenerateTangent(1))
        );
        let mut out = [0.0; 3];
        assert!(matches!(
            orthonormalise_columns_into(&mut Matrix2::<f64>::identity(), &mut out),
            Err(LyapunovError::LengthMismatch { .. })
        ));
        let bad: Result<[f64; 3], _> = map_lyapunov_spectrum(
            |x: &Vector2<f64>| *x,
            |_x: &Vector2<f64>| Matrix2::identity(),
            Vector2::zeros(),
            0,
            10,
        );
        assert_eq!(bad, Err(LyapunovError::InvalidTangentCount { k: 3, n: 2 }));
        let opts = FlowLyapunovOptions {
            dt: -1.0,
            ..FlowLyapunovOptions::default()
        };
        let bad: Result<[f64; 1], _> = flow_lyapunov_spectrum(
            |_t, x: &Vector1<f64>| *x,
            |_t, _x: &Vector1<f64>| SMatrix::<f64, 1, 1>::identity(),
            Vector1::new(1.0),
            &opts,
        );
        assert_eq!(bad, Err(LyapunovError::InvalidTimeStep(-1.0)));
    }

    #[test]
    fn linear_flow_recovers_eigenvalues() {
        // ẋ = diag(0.5, −2) x has λ = {0.5, −2} exactly.
        let a = Matrix2::new(0.5, 0.0, 0.0, -2.0);
        let opts = FlowLyapunovOptions {
            dt: 0.01,
            t0: 0.0,
            n_transient_steps: 0,
            n_steps: 1_000,
            renorm_every: 7,
        };
        let lam: [f64; 2] = flow_lyapunov_spectrum(
            |_t, x: &Vector2<f64>| a * x,
            |_t, _x: &Vector2<f64>| a,
            Vector2::new(1.0, 1.0),
            &opts,
        )
        .expect("linear flow");
        assert!(
            (lam[0] - 0.5).abs() < 1e-8 && (lam[1] + 2.0).abs() < 1e-8,
            "{lam:?}"
        );
    }

    #[test]
    fn accumulator_averages() {
        let mut acc = LyapunovAccumulator::new();
        assert!(acc.exponent().is_nan());
        acc.add(1.0, 0.5);
        acc.add(2.0, 1.5);
        assert_eq!(acc.exponent(), 1.5);
        acc.reset();
        assert_eq!(acc.elapsed(), 0.0);
    }
}

//! Classical fourth-order Runge–Kutta on fixed-size states.
//!
//! x_{n+1} = x_n + h/6 (k1 + 2 k2 + 2 k3 + k4) with k1 = f(t, x), k2 = f(t + h/2, x + h/2 k1),
//! k3 = f(t + h/2, x + h/2 k2), k4 = f(t + h, x + h k3). The gear model has its own stepper
//! ([`super::GearModel::step`]) that evaluates the same formulas with tabulated excitations; this
//! generic one serves reductions, benchmarks and tests.

/// x + a·k, element-wise.
#[inline(always)]
pub fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut out = *x;
    for i in 0..N {
        out[i] += a * k[i];
    }
    out
}

/// The RK4 increment combination x + h/6 (k1 + 2k2 + 2k3 + k4), written into `x`.
#[inline(always)]
pub fn combine<const N: usize>(
    x: &mut [f64; N],
    h: f64,
    k1: &[f64; N],
    k2: &[f64; N],
    k3: &[f64; N],
    k4: &[f64; N],
) {
    let w = h / 6.0;
    for i in 0..N {
        x[i] += w * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
}

/// One classical RK4 step of dx/dt = f(t, x).
pub fn rk4_step<const N: usize>(
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
    t: f64,
    x: &[f64; N],
    h: f64,
) -> [f64; N] {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &axpy(x, 0.5 * h, &k1));
    let k3 = f(t + 0.5 * h, &axpy(x, 0.5 * h, &k2));
    let k4 = f(t + h, &axpy(x, h, &k3));
    let mut out = *x;
    combine(&mut out, h, &k1, &k2, &k3, &k4);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order_on_the_harmonic_oscillator() {
        let f = |_t: f64, x: &[f64; 2]| [x[1], -x[0]];
        let error = |steps: usize| {
            let h = 1.0 / steps as f64;
            let mut x = [1.0, 0.0];
            for n in 0..steps {
                x = rk4_step(f, n as f64 * h, &x, h);
            }
            (x[0] - 1f64.cos()).abs()
        };
        let ratio = error(20) / error(40);
        assert!((ratio - 16.0).abs() < 0.5, "ratio {ratio}");
    }
}

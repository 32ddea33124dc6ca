//! The χ² quantile behind the baselines' alarm limit: [`super::drivetrain_baseline`] alarms at
//! |z| ≥ √χ²₁(1 − α/p), the two-sided normal limit of α spread over p features (Bonferroni).

use super::error::{DiagError, DiagResult};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// q-quantile of χ² with `dof` degrees of freedom (statrs's `inverse_cdf`).
///
/// statrs 0.18 brackets, bisects and finishes with Newton steps on its regularised incomplete
/// gamma; against a Newton polish on the survival function it agrees to 3e-12 relative for
/// dof 1–200 and q up to 1 − 1e-6, so no polish is added here (the unit test holds it to the
/// published tables).
pub fn chi2_quantile(dof: usize, q: f64) -> DiagResult<f64> {
    let invalid = || DiagError::InvalidParameter {
        name: "chi2 quantile",
        reason: format!("need dof >= 1 and 0 < q < 1, got {dof}, {q}"),
    };
    // Checked here, not left to statrs: its inverse_cdf panics outside [0, 1] and returns the
    // support's ends (0, ∞) at q = 0 and 1, which are no threshold.
    if dof == 0 || !(q > 0.0 && q < 1.0) {
        return Err(invalid());
    }
    let x = ChiSquared::new(dof as f64)
        .map_err(|_| invalid())?
        .inverse_cdf(q);
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Published 7-digit table values to 1e-6 relative, and 12-digit references (SciPy's
    /// `chi2.ppf`, an independent implementation) to 1e-10. χ²₀.₉₉₉(50) is 86.660815; 86.660803,
    /// seen quoted, is 1.4e-7 off.
    #[test]
    fn chi2_quantiles_match_tables() {
        const TABLE: f64 = 1e-6;
        const SCIPY: f64 = 1e-10;
        for (dof, q, want, rel) in [
            (1, 0.95, 3.841_459, TABLE),
            (1, 0.99, 6.634_897, TABLE),
            (5, 0.999, 20.515_006, TABLE),
            (10, 0.95, 18.307_038, TABLE),
            (10, 0.99, 23.209_251, TABLE),
            (13, 0.999, 34.528_179, TABLE),
            (21, 0.99, 38.932_173, TABLE),
            (50, 0.999, 86.660_815, TABLE),
            (1, 0.99, 6.634_896_601_021, SCIPY),
            (3, 0.999, 16.266_236_196_238, SCIPY),
            (21, 0.99, 38.932_172_683_516, SCIPY),
            (50, 0.999, 86.660_815_190_403, SCIPY),
        ] {
            let got = chi2_quantile(dof, q).unwrap();
            assert!(
                ((got - want) / want).abs() < rel,
                "chi2({dof}, {q}) = {got}, want {want}"
            );
        }
        assert!(chi2_quantile(0, 0.9).is_err());
        assert!(chi2_quantile(3, 1.0).is_err());
        assert!(chi2_quantile(3, f64::NAN).is_err());
    }
}

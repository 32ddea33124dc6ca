//! How good a run of remaining-useful-life predictions was against the truth: the metrics of
//! Saxena, Celaya, Saha, Saha and Goebel, "Metrics for offline evaluation of prognostic
//! performance", International Journal of Prognostics and Health Management 1 (2010).
//!
//! With the true end of life t_EoL, the true RUL at t is r*(t) = t_EoL − t. Predictions start
//! at t_P (here the component's first alert), and λ ∈ [0, 1] marks the time
//! t_λ = t_P + λ·(t_EoL − t_P):
//!
//! - **α–λ accuracy**: the prediction at t_λ lies in the cone (1 − α)·r* ≤ r ≤ (1 + α)·r*;
//! - **relative accuracy** RA(λ) = 1 − |r*(t_λ) − r(t_λ)| / r*(t_λ);
//! - **prognostic horizon** PH = t_EoL − t_i, t_i the first prediction time from which every
//!   later prediction (before t_EoL) lies within r* ± α·(t_EoL − t_P): Saxena et al.'s band of
//!   constant width, here a share α of the span predicted over (a relative cone would fail every
//!   run in the last window before the failure, where one window's step is most of r*; none:
//!   no horizon);
//! - and, for the interval the predictions carry, its **coverage**: the share of predictions
//!   whose [low, high] holds r*.

use serde::Serialize;

/// One prediction: at time `t_s`, the median RUL and its interval (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RulPrediction {
    /// The time it was made (s).
    pub t_s: f64,
    /// The median remaining life (s).
    pub rul_s: f64,
    /// The interval's lower end (s).
    pub low_s: f64,
    /// The interval's upper end (s).
    pub high_s: f64,
}

/// The metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrognosticMetrics {
    /// α of the accuracy cone.
    pub alpha: f64,
    /// λ of the α–λ check.
    pub lambda: f64,
    /// The prediction nearest t_λ is in the α-cone (`None`: no prediction).
    pub alpha_lambda_ok: Option<bool>,
    /// RA at t_λ (`None`: no prediction).
    pub relative_accuracy: Option<f64>,
    /// The interval of the prediction nearest t_λ holds the truth.
    pub interval_holds_at_lambda: Option<bool>,
    /// Prognostic horizon (s; `None`: the predictions never stay in the cone).
    pub horizon_s: Option<f64>,
    /// Share of the predictions whose interval holds the truth.
    pub coverage: f64,
    /// Predictions before the end of life.
    pub predictions: usize,
}

/// The metrics of `predictions` (in time order) for a component whose predictions start at
/// `start_s` and that truly fails at `eol_s`.
pub fn evaluate(
    predictions: &[RulPrediction],
    start_s: f64,
    eol_s: f64,
    alpha: f64,
    lambda: f64,
) -> PrognosticMetrics {
    let before: Vec<&RulPrediction> = predictions.iter().filter(|p| p.t_s < eol_s).collect();
    let truth = |p: &RulPrediction| eol_s - p.t_s;
    let in_cone = |p: &RulPrediction| {
        let r = truth(p);
        (1.0 - alpha) * r <= p.rul_s && p.rul_s <= (1.0 + alpha) * r
    };
    let holds = |p: &RulPrediction| p.low_s <= truth(p) && truth(p) <= p.high_s;
    let band_s = alpha * (eol_s - start_s);
    let in_band = |p: &RulPrediction| (p.rul_s - truth(p)).abs() <= band_s;
    let t_lambda = start_s + lambda * (eol_s - start_s);
    let at_lambda = before.iter().min_by(|a, b| {
        (a.t_s - t_lambda)
            .abs()
            .total_cmp(&(b.t_s - t_lambda).abs())
    });
    let horizon_s = before
        .iter()
        .rposition(|p| !in_band(p))
        .map_or(Some(0), |last_out| Some(last_out + 1))
        .and_then(|first_in| before.get(first_in))
        .map(|p| eol_s - p.t_s);
    PrognosticMetrics {
        alpha,
        lambda,
        alpha_lambda_ok: at_lambda.map(|p| in_cone(p)),
        relative_accuracy: at_lambda.map(|p| 1.0 - (truth(p) - p.rul_s).abs() / truth(p)),
        interval_holds_at_lambda: at_lambda.map(|p| holds(p)),
        horizon_s,
        coverage: if before.is_empty() {
            0.0
        } else {
            before.iter().filter(|p| holds(p)).count() as f64 / before.len() as f64
        },
        predictions: before.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(t_s: f64, rul_s: f64) -> RulPrediction {
        RulPrediction {
            t_s,
            rul_s,
            low_s: 0.8 * rul_s,
            high_s: 1.2 * rul_s,
        }
    }

    #[test]
    fn perfect_predictions_have_the_whole_horizon_and_full_accuracy() {
        let run: Vec<RulPrediction> = (0..10)
            .map(|k| p(10.0 * k as f64, 100.0 - 10.0 * k as f64))
            .collect();
        let m = evaluate(&run, 0.0, 100.0, 0.2, 0.5);
        assert_eq!(m.alpha_lambda_ok, Some(true));
        assert_eq!(m.relative_accuracy, Some(1.0));
        assert_eq!(m.horizon_s, Some(100.0));
        assert_eq!(m.coverage, 1.0);
        assert_eq!(m.predictions, 10);
    }

    #[test]
    fn the_horizon_starts_after_the_last_prediction_outside_the_cone() {
        // Truth 100 − t; the first three predictions are 50 % long (off by 35–50 s, beyond the
        // band of 0.2·100 s), then exact.
        let run: Vec<RulPrediction> = (0..10)
            .map(|k| {
                let t = 10.0 * k as f64;
                p(t, (100.0 - t) * if k < 3 { 1.5 } else { 1.0 })
            })
            .collect();
        let m = evaluate(&run, 0.0, 100.0, 0.2, 0.5);
        assert_eq!(m.horizon_s, Some(70.0), "from t = 30 s on");
        // At λ = 0.5 (t = 50 s) the prediction is exact.
        assert_eq!(m.relative_accuracy, Some(1.0));
        // The 1.5× predictions' interval [1.2, 1.8]·r* misses the truth: 7 of 10 hold it.
        assert!((m.coverage - 0.7).abs() < 1e-12);
        let late = evaluate(&run[..2], 0.0, 100.0, 0.2, 0.5);
        assert_eq!((late.horizon_s, late.alpha_lambda_ok), (None, Some(false)));
        assert_eq!(late.relative_accuracy, Some(0.5));
    }
}

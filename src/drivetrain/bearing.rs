//! Rolling-element bearings and their defect frequencies.
//!
//! With shaft speed f (inner race turning, outer race fixed), n rolling elements of diameter d on
//! pitch diameter D and contact angle φ (Randall 2011, §2.3.1; SKF bearing handbook):
//! - FTF (cage) = f/2·(1 − d/D·cos φ);
//! - BPFO (outer race) = n·f/2·(1 − d/D·cos φ);
//! - BPFI (inner race) = n·f/2·(1 + d/D·cos φ);
//! - BSF (ball spin) = D/(2d)·f·(1 − (d/D·cos φ)²).
//!
//! Some tables (e.g. the Case Western Reserve University bearing data center's) list 2·BSF, the
//! rate at which a ball defect strikes *both* races.

use serde::Serialize;

/// A rolling-element bearing on a shaft.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bearing {
    /// Its unique name.
    pub name: String,
    /// The shaft it supports.
    pub shaft: String,
    /// Number of rolling elements n (≥ 1).
    pub balls: usize,
    /// Rolling-element diameter d (m, 0 < d < D).
    pub ball_diameter_m: f64,
    /// Pitch diameter D (m).
    pub pitch_diameter_m: f64,
    /// Contact angle φ (degrees, 0 ≤ φ < 90).
    pub contact_angle_deg: f64,
}

/// Defect frequencies of one bearing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BearingFrequencies {
    /// Bearing name.
    pub name: String,
    /// Its shaft.
    pub shaft: String,
    /// Shaft speed (Hz).
    pub shaft_hz: f64,
    /// Fundamental train (cage) frequency (Hz).
    pub ftf_hz: f64,
    /// Ball pass frequency, outer race (Hz).
    pub bpfo_hz: f64,
    /// Ball pass frequency, inner race (Hz).
    pub bpfi_hz: f64,
    /// Ball spin frequency (Hz); a ball defect shows at 2·BSF.
    pub bsf_hz: f64,
}

impl Bearing {
    /// FTF, BPFO, BPFI and BSF at shaft speed `shaft_hz` (see the [module docs](self)).
    pub fn frequencies(&self, shaft_hz: f64) -> BearingFrequencies {
        let ratio = self.ball_diameter_m / self.pitch_diameter_m
            * self.contact_angle_deg.to_radians().cos();
        let n = self.balls as f64;
        BearingFrequencies {
            name: self.name.clone(),
            shaft: self.shaft.clone(),
            shaft_hz,
            ftf_hz: shaft_hz / 2.0 * (1.0 - ratio),
            bpfo_hz: n * shaft_hz / 2.0 * (1.0 - ratio),
            bpfi_hz: n * shaft_hz / 2.0 * (1.0 + ratio),
            bsf_hz: self.pitch_diameter_m / (2.0 * self.ball_diameter_m)
                * shaft_hz
                * (1.0 - ratio * ratio),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative agreement to the digits a table gives.
    fn agrees(value: f64, published: f64) {
        let rel = (value - published).abs() / published;
        assert!(
            rel < 1e-4,
            "{value} vs published {published} (rel {rel:.1e})"
        );
    }

    /// CWRU bearing data center, drive-end SKF 6205-2RS JEM: 9 balls, d = 0.3126 in,
    /// D = 1.537 in, φ = 0; multiples of shaft speed BPFI 5.4152, BPFO 3.5848, FTF 0.39828,
    /// ball 4.7135 (= 2·BSF). (The formula gives FTF 0.39831; the table's 0.39828 agrees to the
    /// 4 digits the geometry carries.)
    #[test]
    fn case_western_6205() {
        let inch = 0.0254;
        let b = Bearing {
            name: "drive end".into(),
            shaft: "motor".into(),
            balls: 9,
            ball_diameter_m: 0.3126 * inch,
            pitch_diameter_m: 1.537 * inch,
            contact_angle_deg: 0.0,
        };
        let f = b.frequencies(1.0);
        agrees(f.bpfi_hz, 5.4152);
        agrees(f.bpfo_hz, 3.5848);
        agrees(f.ftf_hz, 0.39828);
        agrees(2.0 * f.bsf_hz, 4.7135);
        let g = b.frequencies(29.95);
        agrees(g.bpfi_hz, 5.4152 * 29.95);
        assert_eq!(g.shaft_hz, 29.95);
    }

    #[test]
    fn contact_angle_lowers_the_ratio() {
        let mut b = Bearing {
            name: "b".into(),
            shaft: "s".into(),
            balls: 10,
            ball_diameter_m: 0.01,
            pitch_diameter_m: 0.05,
            contact_angle_deg: 60.0,
        };
        let f = b.frequencies(10.0);
        // d/D·cos 60° = 0.1: BPFO = 10·10/2·0.9 = 45, BPFI = 55, FTF = 4.5, BSF = 2.5·10·0.99.
        assert!((f.bpfo_hz - 45.0).abs() < 1e-9 && (f.bpfi_hz - 55.0).abs() < 1e-9);
        assert!((f.ftf_hz - 4.5).abs() < 1e-9 && (f.bsf_hz - 24.75).abs() < 1e-9);
        b.contact_angle_deg = 0.0;
        assert!(b.frequencies(10.0).bpfo_hz < f.bpfo_hz);
    }
}

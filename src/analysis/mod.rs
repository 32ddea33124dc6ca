//! The tools the article uses to study the model: Poincaré sections, spectra, Lyapunov exponents,
//! the 0-1 test, regime classification and bifurcation sweeps.
//!
//! Estimators ([`lyapunov`], [`zero_one`], [`spectrum`], [`clusters`], [`correlation_dim`]) take
//! plain slices or closures; [`simulation`] and [`bifurcation`] drive the model through them.

pub mod article;
pub mod bifurcation;
pub mod clusters;
pub mod correlation_dim;
pub mod fft;
pub mod lyapunov;
pub mod plane_grid;
pub mod poincare;
pub mod regime;
pub mod simulation;
pub mod spectrum;
pub mod stats;
pub mod summary;
pub mod zero_one;

pub use poincare::{Section, SectionPoint};
pub use regime::Regime;
pub use simulation::{simulate, RunPlan, Simulation};

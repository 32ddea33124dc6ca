//! Sharing assets between the nodes of one Zenoh network (issue 12): every node sees the live
//! members through their liveliness tokens and computes the same owner for each asset.
//!
//! - [`assignment`]: the pure function from members and assets to owners;
//! - [`view`]: one node's view of members and assets, and what it owns;
//! - [`simulation`]: the assignment at internet scale, for the figures.

pub mod assignment;
pub mod simulation;
pub mod view;

//! Why a board cannot start.

/// Why a board cannot start.
#[derive(Debug, thiserror::Error)]
pub enum BoardError {
    /// The config does not allow the address, or a file is wrong.
    #[error(transparent)]
    Config(#[from] super::auth::BoardConfigError),
    /// The runtime, a socket or a subscription failed.
    #[error("board: {what}: {reason}")]
    Start {
        /// What was being started.
        what: String,
        /// Why it failed.
        reason: String,
    },
}

impl BoardError {
    /// `what` could not be started, for `reason`.
    pub fn start(what: impl Into<String>, reason: impl ToString) -> Self {
        BoardError::Start {
            what: what.into(),
            reason: reason.to_string(),
        }
    }
}

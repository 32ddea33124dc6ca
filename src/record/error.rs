//! What can go wrong with a recording, written or read.

/// What can go wrong with a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP layer.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The file.
        path: String,
        /// What the mcap crate said.
        message: String,
    },
    /// A message could not be encoded.
    #[error("encoding a message: {0}")]
    Encode(String),
    /// The file is not an MCAP recording, or holds nothing readable.
    #[error("{path}: {reason}")]
    NotMcap {
        /// The file.
        path: String,
        /// Why nothing could be read (empty, no MCAP magic, damaged from the start).
        reason: String,
    },
    /// The recorder's configuration cannot work.
    #[error("recorder configuration: {0}")]
    Config(String),
    /// The recorder's background thread is gone (it panicked, or it was already finished).
    #[error("recorder thread: {0}")]
    Thread(String),
    /// The recording ended without a properly finished last file: the last file could not be
    /// finished, or recording was impossible when it ended.
    #[error("recording ended incomplete ({dropped} messages dropped in all): {error}")]
    Incomplete {
        /// The last write error.
        error: String,
        /// Messages dropped over the whole recording.
        dropped: u64,
    },
}

impl RecordError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        RecordError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// An MCAP-layer error on `path`; an I/O error underneath becomes [`RecordError::Io`], so
    /// that its words (`No space left on device`) are kept.
    pub fn mcap(path: &std::path::Path, error: mcap::McapError) -> Self {
        match error {
            mcap::McapError::Io(source) => RecordError::io(path, source),
            other => RecordError::Mcap {
                path: path.display().to_string(),
                message: other.to_string(),
            },
        }
    }
}

//! Errors of the model layer.

use thiserror::Error;

/// A configuration that cannot be used, with the key, what was found and what is allowed.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// A section name that the format does not have.
    #[error("unknown section [{section}]; allowed sections: {allowed}")]
    UnknownSection {
        /// The section as written.
        section: String,
        /// The sections that exist.
        allowed: String,
    },
    /// A key that its section does not have.
    #[error("unknown key `{key}`; allowed keys in its section: {allowed}")]
    UnknownKey {
        /// `section.key` as written.
        key: String,
        /// The keys of that section.
        allowed: String,
    },
    /// A value of the wrong type or out of range.
    #[error("invalid value for `{key}`: {value}; allowed: {allowed}")]
    Invalid {
        /// `section.key`.
        key: String,
        /// The value as found.
        value: String,
        /// What the key accepts.
        allowed: String,
    },
    /// A `--set` argument that is not `section.key=value`.
    #[error("malformed override `{text}`: expected section.key=value")]
    MalformedOverride {
        /// The argument.
        text: String,
    },
    /// A preset name that does not exist.
    #[error("unknown preset `{name}`; allowed: {allowed}")]
    UnknownPreset {
        /// The name given.
        name: String,
        /// The presets that exist.
        allowed: String,
    },
    /// The configuration file could not be read.
    #[error("cannot read configuration file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The configuration is not valid TOML.
    #[error("{origin} is not valid TOML: {message}")]
    Parse {
        /// Where the text came from.
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A derived quantity that makes no physical sense (for example no involute contact).
    #[error("the configuration is physically impossible: {0}")]
    Impossible(String),
    /// A bug: defaults that do not fit the schema.
    #[error("internal configuration error: {0}")]
    Internal(String),
}

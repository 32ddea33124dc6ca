//! Who may do what on the board (`docs/production/board.toml`): the roles of
//! `docs/production/` — a *viewer* sees, an *operator* also acknowledges and shelves — given to
//! users (HTTP basic) and tokens (`Authorization: Bearer …`), and the TLS files. Without a
//! config file the board has no users: it serves loopback only, and every request is an
//! operator that names itself (a single-desk set-up; `check_bind` refuses anything else).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use base64::Engine;
use serde::{Deserialize, Serialize};

/// A role of `docs/production/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Sees the pages and the live updates, downloads recordings.
    Viewer,
    /// Also acknowledges, shelves and unshelves alarms.
    Operator,
}

impl Role {
    /// The wire word.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Operator => "operator",
        }
    }
}

/// A user of HTTP basic authentication.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserEntry {
    /// User name (what alarm commands carry as `user`).
    pub name: String,
    /// Password, as in Zenoh's `users.txt` (keep the file readable by the service only).
    pub password: String,
    /// Its role.
    pub role: Role,
}

/// A bearer token (for SCADA and scripts).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TokenEntry {
    /// Who holds it (what alarm commands carry as `user`).
    pub name: String,
    /// The token (at least 16 characters).
    pub token: String,
    /// Its role.
    pub role: Role,
}

/// The board's TLS files (PEM; the key PKCS#8, as `docs/production/make-certs.sh` makes them).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsFiles {
    /// Certificate chain.
    pub certificate: PathBuf,
    /// Private key.
    pub private_key: PathBuf,
}

/// `board.toml`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardConfig {
    /// Serve HTTPS with these files.
    #[serde(default)]
    pub tls: Option<TlsFiles>,
    /// Users (`[[user]]`).
    #[serde(default, rename = "user")]
    pub users: Vec<UserEntry>,
    /// Tokens (`[[token]]`).
    #[serde(default, rename = "token")]
    pub tokens: Vec<TokenEntry>,
}

/// A board config that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BoardConfigError {
    /// The file cannot be read.
    #[error("board config {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A key is wrong (unknown, missing, of the wrong type, or a role not in `viewer`,
    /// `operator`).
    #[error("board config {path}: key `{key}`: {reason}")]
    Key {
        /// The file.
        path: String,
        /// The key's path (`user[1].role`).
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The address cannot be served with this config.
    #[error("--http {addr}: {reason}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why not.
        reason: String,
    },
}

/// Who made a request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Principal {
    /// The user's or token's name; `None` for the anonymous desk of a board without users.
    pub name: Option<String>,
    /// What it may do.
    pub role: Role,
}

/// Why a request is not let in.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AuthError {
    /// No `Authorization` header where the board has users.
    #[error("credentials required (HTTP basic or a bearer token)")]
    Missing,
    /// The header is not `Basic <base64 user:password>` or `Bearer <token>`.
    #[error("malformed Authorization header")]
    Malformed,
    /// Unknown user, wrong password or unknown token.
    #[error("unknown user or token, or wrong password")]
    Refused,
}

impl BoardConfig {
    /// Reads `path` (TOML); every wrong key is named with its path.
    pub fn load(path: &Path) -> Result<Self, BoardConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| BoardConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the TOML `text` of the file `path`.
    pub fn parse(text: &str, path: &str) -> Result<Self, BoardConfigError> {
        let key_error = |key: String, reason: String| BoardConfigError::Key {
            path: path.to_string(),
            key,
            reason,
        };
        let de = toml::Deserializer::new(text);
        let config: BoardConfig = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            key_error(key, e.into_inner().message().to_string())
        })?;
        for (i, t) in config.tokens.iter().enumerate() {
            if t.token.chars().count() < 16 {
                return Err(key_error(
                    format!("token[{i}].token"),
                    "at least 16 characters".into(),
                ));
            }
        }
        for (i, u) in config.users.iter().enumerate() {
            if u.name.is_empty() || u.name.contains(':') {
                return Err(key_error(
                    format!("user[{i}].name"),
                    "a non-empty name without `:`".into(),
                ));
            }
        }
        Ok(config)
    }

    /// Whether anyone must sign in.
    pub fn has_credentials(&self) -> bool {
        !(self.users.is_empty() && self.tokens.is_empty())
    }

    /// Refuses to serve beyond loopback without users and TLS: an open operator desk, or
    /// passwords in clear, on a plant network.
    pub fn check_bind(&self, addr: SocketAddr) -> Result<(), BoardConfigError> {
        if addr.ip().is_loopback() {
            return Ok(());
        }
        let reason = match (self.has_credentials(), self.tls.is_some()) {
            (true, true) => return Ok(()),
            (false, _) => {
                "a board beyond loopback needs users or tokens (--board-config, [[user]])"
            }
            (true, false) => "a board beyond loopback needs TLS (--board-config, [tls])",
        };
        Err(BoardConfigError::Bind {
            addr,
            reason: reason.into(),
        })
    }

    /// Who sent the `Authorization` header `header`.
    pub fn authenticate(&self, header: Option<&str>) -> Result<Principal, AuthError> {
        if !self.has_credentials() {
            return Ok(Principal {
                name: None,
                role: Role::Operator,
            });
        }
        let header = header.ok_or(AuthError::Missing)?.trim();
        let (scheme, value) = header.split_once(' ').ok_or(AuthError::Malformed)?;
        let value = value.trim();
        if scheme.eq_ignore_ascii_case("basic") {
            let decoded = base64::engine::general_purpose::STANDARD
                .decode(value)
                .map_err(|_| AuthError::Malformed)?;
            let text = String::from_utf8(decoded).map_err(|_| AuthError::Malformed)?;
            let (name, password) = text.split_once(':').ok_or(AuthError::Malformed)?;
            // Every user is compared, so the time taken does not tell which names exist.
            let found = self.users.iter().fold(None, |found, u| {
                let hit = constant_time_eq(u.name.as_bytes(), name.as_bytes())
                    & constant_time_eq(u.password.as_bytes(), password.as_bytes());
                if hit {
                    Some(u)
                } else {
                    found
                }
            });
            found
                .map(|u| Principal {
                    name: Some(u.name.clone()),
                    role: u.role,
                })
                .ok_or(AuthError::Refused)
        } else if scheme.eq_ignore_ascii_case("bearer") {
            let found = self.tokens.iter().fold(None, |found, t| {
                if constant_time_eq(t.token.as_bytes(), value.as_bytes()) {
                    Some(t)
                } else {
                    found
                }
            });
            found
                .map(|t| Principal {
                    name: Some(t.name.clone()),
                    role: t.role,
                })
                .ok_or(AuthError::Refused)
        } else {
            Err(AuthError::Malformed)
        }
    }
}

/// Byte equality in time that depends on the lengths only.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
[[user]]
name = "viewer"
password = "change-me-viewer"
role = "viewer"

[[user]]
name = "operator"
password = "change-me-operator"
role = "operator"

[[token]]
name = "scada"
token = "0123456789abcdef0123"
role = "viewer"
"#;

    fn basic(user: &str, password: &str) -> String {
        format!(
            "Basic {}",
            base64::engine::general_purpose::STANDARD.encode(format!("{user}:{password}"))
        )
    }

    #[test]
    fn users_and_tokens_get_their_roles_and_nothing_else_gets_in() {
        let c = BoardConfig::parse(FILE, "board.toml").expect("parses");
        let who = |h: &str| c.authenticate(Some(h));
        assert_eq!(
            who(&basic("operator", "change-me-operator")),
            Ok(Principal {
                name: Some("operator".into()),
                role: Role::Operator
            })
        );
        assert_eq!(
            who(&basic("viewer", "change-me-viewer")).map(|p| p.role),
            Ok(Role::Viewer)
        );
        assert_eq!(
            who("Bearer 0123456789abcdef0123").map(|p| p.name),
            Ok(Some("scada".into()))
        );
        assert_eq!(
            who(&basic("viewer", "change-me-operator")),
            Err(AuthError::Refused)
        );
        assert_eq!(who(&basic("nobody", "x")), Err(AuthError::Refused));
        assert_eq!(who("Bearer 0123456789abcdef012"), Err(AuthError::Refused));
        assert_eq!(who("Basic !!!"), Err(AuthError::Malformed));
        assert_eq!(who("Digest x"), Err(AuthError::Malformed));
        assert_eq!(c.authenticate(None), Err(AuthError::Missing));
    }

    #[test]
    fn without_users_the_board_is_an_operator_desk_on_loopback_only() {
        let c = BoardConfig::default();
        assert_eq!(c.authenticate(None).map(|p| p.role), Ok(Role::Operator));
        assert!(c
            .check_bind("127.0.0.1:8080".parse().expect("addr"))
            .is_ok());
        assert!(c.check_bind("[::1]:8080".parse().expect("addr")).is_ok());
        let e = c
            .check_bind("0.0.0.0:8080".parse().expect("addr"))
            .expect_err("open desk refused");
        assert!(e.to_string().contains("users or tokens"), "{e}");
        let users = BoardConfig::parse(FILE, "board.toml").expect("parses");
        let e = users
            .check_bind("10.1.0.5:8443".parse().expect("addr"))
            .expect_err("clear passwords refused");
        assert!(e.to_string().contains("TLS"), "{e}");
    }

    #[test]
    fn the_production_file_parses_and_may_serve_the_plant_network() {
        let c = BoardConfig::parse(
            include_str!("../../docs/production/board.toml"),
            "docs/production/board.toml",
        )
        .expect("the shipped file parses");
        assert!(c.tls.is_some() && c.has_credentials());
        assert!(c.check_bind("10.1.0.5:8443".parse().expect("addr")).is_ok());
        let roles: Vec<(&str, Role)> = c.users.iter().map(|u| (u.name.as_str(), u.role)).collect();
        assert_eq!(
            roles,
            [("viewer", Role::Viewer), ("operator", Role::Operator)]
        );
    }

    #[test]
    fn a_wrong_key_is_named_with_its_path_and_the_allowed_values() {
        let e = BoardConfig::parse(
            "[[user]]\nname = \"a\"\npassword = \"b\"\nrole = \"admin\"\n",
            "board.toml",
        )
        .expect_err("unknown role");
        let text = e.to_string();
        assert!(text.contains("user[0].role"), "{text}");
        assert!(
            text.contains("viewer") && text.contains("operator"),
            "{text}"
        );
        let e = BoardConfig::parse("listen = 1\n", "board.toml").expect_err("unknown key");
        assert!(e.to_string().contains("listen"), "{e}");
        let e = BoardConfig::parse(
            "[[token]]\nname = \"s\"\ntoken = \"short\"\nrole = \"viewer\"\n",
            "board.toml",
        )
        .expect_err("short token");
        assert!(e.to_string().contains("token[0].token"), "{e}");
    }
}

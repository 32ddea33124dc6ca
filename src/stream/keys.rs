//! The one place key expressions are built (`architecture.md`: `<prefix>/<asset>/vibration`, …).

/// The default key prefix.
pub const DEFAULT_PREFIX: &str = "geartwin";

/// `<prefix>/<asset>/vibration`: frames into the node.
pub fn vibration(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/vibration")
}

/// The asset of a `<prefix>/<asset>/<leaf>` key, if the key has that shape.
pub fn asset_of<'a>(prefix: &str, key: &'a str) -> Option<&'a str> {
    let rest = key.strip_prefix(prefix)?.strip_prefix('/')?;
    let (asset, _) = rest.split_once('/')?;
    (!asset.is_empty()).then_some(asset)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip() {
        let k = vibration(DEFAULT_PREFIX, "wt07-hss");
        assert_eq!(k, "geartwin/wt07-hss/vibration");
        assert_eq!(asset_of(DEFAULT_PREFIX, &k), Some("wt07-hss"));
        assert_eq!(asset_of(DEFAULT_PREFIX, "other/x/vibration"), None);
        assert_eq!(asset_of(DEFAULT_PREFIX, "geartwin//vibration"), None);
    }
}

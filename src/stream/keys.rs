//! The one place key expressions are built (`architecture.md`: `<prefix>/<asset>/vibration`, …).

/// The default key prefix.
pub const DEFAULT_PREFIX: &str = "geartwin";

/// `<prefix>/<asset>/vibration`: frames into the node.
pub fn vibration(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/vibration")
}

/// `<prefix>/<asset>/twin`: the model's prediction.
pub fn twin(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/twin")
}

/// `<prefix>/<asset>/diagnosis`: one diagnosed window.
pub fn diagnosis(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/diagnosis")
}

/// `<prefix>/<asset>/alarm`: alarm state changes.
pub fn alarm(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/alarm")
}

/// `<prefix>/<asset>/alarm/ack`: operator commands into the node.
pub fn alarm_ack(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/alarm/ack")
}

/// `<prefix>/<asset>/view`: what the board and Foxglove draw of a window (spectra, sections).
pub fn view(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/view")
}

/// `<prefix>/<asset>/status`: the queryable for late joiners.
pub fn status(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/status")
}

/// `<prefix>/<asset>/log`: rejected inputs and node notices as `foxglove.Log` (MCAP only).
pub fn log(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/log")
}

/// `<prefix>/@live/<node>`: the node's liveliness token.
pub fn liveliness(prefix: &str, node: &str) -> String {
    format!("{prefix}/@live/{node}")
}

/// `<prefix>/@live/*`: every node's token.
pub fn all_liveliness(prefix: &str) -> String {
    format!("{prefix}/@live/*")
}

/// `<prefix>/<asset>/state`: the asset's retained state (published by its owner, kept by every
/// node).
pub fn asset_state(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/state")
}

/// `<prefix>/<asset>/commission`: a drivetrain asset's online commissioning (queryable: its
/// bins and their state).
pub fn commission(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/commission")
}

/// `<prefix>/<asset>/commission/command`: `finish` or `reset` the commissioning.
pub fn commission_command(prefix: &str, asset: &str) -> String {
    format!("{prefix}/{asset}/commission/command")
}

/// `<prefix>/@fleet/<node>/<capacity>`: the liveliness token of a fleet member, with the most
/// assets it takes (a token has no payload, so the capacity is in the key).
pub fn fleet_member(prefix: &str, node: &str, capacity: usize) -> String {
    format!("{prefix}/@fleet/{node}/{capacity}")
}

/// `<prefix>/@fleet/*/*`: every fleet member's token.
pub fn all_fleet_members(prefix: &str) -> String {
    format!("{prefix}/@fleet/*/*")
}

/// The (node, capacity) of a [`fleet_member`] key.
pub fn member_of<'a>(prefix: &str, key: &'a str) -> Option<(&'a str, usize)> {
    let rest = key.strip_prefix(prefix)?.strip_prefix("/@fleet/")?;
    let (node, capacity) = rest.split_once('/')?;
    Some((node, capacity.parse().ok()?)).filter(|(n, _)| !n.is_empty())
}

/// `<prefix>/@node/<node>/ownership`: the node's ownership changes (who, which assets, why).
pub fn ownership(prefix: &str, node: &str) -> String {
    format!("{prefix}/@node/{node}/ownership")
}

/// `<prefix>/@node/<node>/status`: the node-wide status (MCAP and queryable).
pub fn node_status(prefix: &str, node: &str) -> String {
    format!("{prefix}/@node/{node}/status")
}

/// `<prefix>/*/<leaf>`: one leaf of every asset, e.g. `geartwin/*/vibration`.
pub fn every_asset(prefix: &str, leaf: &str) -> String {
    format!("{prefix}/*/{leaf}")
}

/// Whether `asset` can be a key chunk and an MCAP topic part: 1–64 of `A–Z a–z 0–9 _ . -`.
pub fn is_valid_asset(asset: &str) -> bool {
    (1..=64).contains(&asset.len())
        && asset
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'))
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
        assert_eq!(alarm_ack("gt", "a1"), "gt/a1/alarm/ack");
        assert_eq!(asset_of("gt", &alarm_ack("gt", "a1")), Some("a1"));
        assert_eq!(liveliness("gt", "n1"), "gt/@live/n1");
        let m = fleet_member("gt", "n1", 35);
        assert_eq!(m, "gt/@fleet/n1/35");
        assert_eq!(member_of("gt", &m), Some(("n1", 35)));
        assert_eq!(member_of("gt", "gt/@fleet/n1/x"), None);
        assert_eq!(member_of("gt", "gt/@fleet//3"), None);
        assert_eq!(asset_of("gt", &asset_state("gt", "a1")), Some("a1"));
        assert!(is_valid_asset("wt07-hss.1_a"));
        assert!(!is_valid_asset("wt/07") && !is_valid_asset("") && !is_valid_asset("*"));
    }
}

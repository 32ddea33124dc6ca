//! File names of a recording's files and the UTC times they carry (no time-zone database: UTC
//! only, from the Unix clock).

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordTarget {
    /// One named file, e.g. `out.mcap`; rotation continues with `out-0001.mcap`,
    /// `out-0002.mcap`, … beside it. Existing files of those names are replaced.
    File(PathBuf),
    /// A folder (created if missing) of `geartwin-<UTC yyyymmddThhmmssZ>-<nnnn>.mcap` files, the
    /// time being when each file was opened and `nnnn` its number in the recording from `0000`.
    /// A name that already exists is never replaced; the number moves on instead.
    Dir(PathBuf),
}

impl RecordTarget {
    /// The path of file number `index` (0 for the first) opened at `opened_at`.
    pub fn file_path(&self, index: u32, opened_at: SystemTime) -> PathBuf {
        match self {
            RecordTarget::File(path) => rotated_file_name(path, index),
            RecordTarget::Dir(dir) => dir.join(format!(
                "geartwin-{}-{index:04}.mcap",
                utc_compact(opened_at)
            )),
        }
    }
}

/// `out.mcap` for index 0, `out-0001.mcap` for 1, …; a path without an extension gets none.
pub fn rotated_file_name(path: &Path, index: u32) -> PathBuf {
    if index == 0 {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{index:04}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{index:04}"),
    };
    path.with_file_name(name)
}

/// The civil UTC date and time of `t`: (year, month, day, hour, minute, second, nanosecond).
/// Times before 1970 clamp to the epoch.
pub fn utc_parts(t: SystemTime) -> (i64, u32, u32, u32, u32, u32, u32) {
    let since = t.duration_since(UNIX_EPOCH).unwrap_or(Duration::ZERO);
    let secs = since.as_secs() as i64;
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400) as u32;
    // Howard Hinnant's days-to-civil algorithm.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (
        year,
        month,
        day,
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        since.subsec_nanos(),
    )
}

/// `yyyymmddThhmmssZ`, for file names.
pub fn utc_compact(t: SystemTime) -> String {
    let (y, mo, d, h, mi, s, _) = utc_parts(t);
    format!("{y:04}{mo:02}{d:02}T{h:02}{mi:02}{s:02}Z")
}

/// RFC 3339 with milliseconds, e.g. `2025-06-01T12:00:00.250Z`.
pub fn utc_rfc3339(t: SystemTime) -> String {
    let (y, mo, d, h, mi, s, ns) = utc_parts(t);
    format!(
        "{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{:03}Z",
        ns / 1_000_000
    )
}

/// Nanoseconds since the Unix epoch (0 before it, saturating far after it).
pub fn unix_ns(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(secs: u64, nanos: u32) -> SystemTime {
        UNIX_EPOCH + Duration::new(secs, nanos)
    }

    #[test]
    fn utc_times_match_known_dates() {
        assert_eq!(utc_compact(at(0, 0)), "19700101T000000Z");
        // 2000-02-29 (a leap day in a century leap year) 12:34:56.
        assert_eq!(utc_compact(at(951_827_696, 0)), "20000229T123456Z");
        assert_eq!(
            utc_rfc3339(at(1_748_779_200, 250_000_000)),
            "2025-06-01T12:00:00.250Z"
        );
        assert_eq!(utc_compact(at(4_102_444_799, 0)), "20991231T235959Z");
        assert_eq!(unix_ns(at(1, 5)), 1_000_000_005);
    }

    #[test]
    fn rotated_names() {
        let f = RecordTarget::File(PathBuf::from("/data/out.mcap"));
        assert_eq!(f.file_path(0, at(0, 0)), PathBuf::from("/data/out.mcap"));
        assert_eq!(
            f.file_path(1, at(0, 0)),
            PathBuf::from("/data/out-0001.mcap")
        );
        assert_eq!(
            f.file_path(12, at(0, 0)),
            PathBuf::from("/data/out-0012.mcap")
        );
        assert_eq!(
            rotated_file_name(Path::new("rec"), 2),
            PathBuf::from("rec-0002")
        );
        let d = RecordTarget::Dir(PathBuf::from("/data"));
        assert_eq!(
            d.file_path(3, at(951_827_696, 0)),
            PathBuf::from("/data/geartwin-20000229T123456Z-0003.mcap")
        );
    }
}

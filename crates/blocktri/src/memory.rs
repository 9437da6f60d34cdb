//! The memory a solve may take, checked before its large allocations.
//!
//! A sparse factor of a whole sequence can need more memory than the machine has (its
//! fill grows as `n^(4/3)` on a 3D+t complex). On Linux an allocation that large still
//! succeeds, and the process is killed by the kernel as its pages are touched, minutes
//! later and without a word. So each factorisation and the eigensolver's Krylov basis
//! first estimate their bytes and compare them with what is available:
//! [`SPACETIME_MEMORY_LIMIT`](LIMIT_VARIABLE) where it is set, else the system's available
//! memory (`MemAvailable` on Linux) and the remaining limit of the process's control
//! group, whichever is smaller (read by the `sysinfo` crate). A request larger than that
//! is a [`BlockTriError::OutOfMemory`] naming both figures (docs/solvers.md, "Memory").

use crate::BlockTriError;
use std::fmt;

/// The environment variable that sets the memory a solve may take, in bytes or with a
/// unit: `500M`, `8G`, `1.5GiB` (binary: K, M, G, T, with or without `iB`) or `8GB`
/// (decimal: kB, MB, GB, TB). It replaces the system's figure, in either direction.
pub const LIMIT_VARIABLE: &str = "SPACETIME_MEMORY_LIMIT";

/// Below this many bytes a request is not compared with the system's figure (reading it
/// costs a few system calls); with [`LIMIT_VARIABLE`] set, every request is.
const QUIET_BELOW: u64 = 256 << 20;

/// Where the figure a request was compared with came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemorySource {
    /// The system's available memory.
    System,
    /// The remaining limit of the process's control group.
    ControlGroup,
    /// [`LIMIT_VARIABLE`].
    Variable,
}

impl fmt::Display for MemorySource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MemorySource::System => "the system's available memory; SPACETIME_MEMORY_LIMIT replaces that figure",
            MemorySource::ControlGroup => {
                "what this process's control group (cgroup) limit leaves; SPACETIME_MEMORY_LIMIT replaces that figure"
            }
            MemorySource::Variable => "as SPACETIME_MEMORY_LIMIT sets",
        })
    }
}

/// A byte count as people read it: `512 B`, `3.4 MB`, `25.1 GB` (decimal units).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bytes(pub u64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = self.0 as f64;
        match self.0 {
            0..=999 => write!(f, "{} B", self.0),
            1_000..=999_999 => write!(f, "{:.1} kB", b / 1e3),
            1_000_000..=999_999_999 => write!(f, "{:.1} MB", b / 1e6),
            1_000_000_000..=999_999_999_999 => write!(f, "{:.1} GB", b / 1e9),
            _ => write!(f, "{:.1} TB", b / 1e12),
        }
    }
}

/// The memory a solve may take now and where the figure came from; `None` where neither
/// the variable is set nor the system reports one.
pub fn available() -> Result<Option<(u64, MemorySource)>, BlockTriError> {
    if let Some(limit) = limit_from_variable()? {
        return Ok(Some((limit, MemorySource::Variable)));
    }
    Ok(from_system())
}

/// Refuses a request of `needed` bytes that is more than [`available`]; `what` names it
/// in the error (called only then).
pub fn ensure(needed: u64, what: impl FnOnce() -> String) -> Result<(), BlockTriError> {
    if needed < QUIET_BELOW && limit_from_variable()?.is_none() {
        return Ok(());
    }
    within(needed, available()?, what)
}

/// [`ensure`] against the figure found (`None`: none, so anything goes).
fn within(needed: u64, found: Option<(u64, MemorySource)>, what: impl FnOnce() -> String) -> Result<(), BlockTriError> {
    match found {
        Some((available, source)) if needed > available => {
            Err(BlockTriError::OutOfMemory { what: what(), needed, available, limited_by: source })
        }
        _ => Ok(()),
    }
}

/// `n` values of `bytes` each, saturating (an estimate that overflows is too large anyway).
pub fn times(n: usize, bytes: usize) -> u64 {
    (n as u64).saturating_mul(bytes as u64)
}

/// The system's available memory, or what the control group's limit leaves where it
/// sets one below the machine's memory: that limit less the group's anonymous memory.
/// (sysinfo's own `free_memory` of a group is its limit less its usage, page cache
/// included, which the kernel reclaims before it kills: counted so, a machine after a
/// large build would refuse solves that fit.)
fn from_system() -> Option<(u64, MemorySource)> {
    let mut system = sysinfo::System::new();
    system.refresh_memory();
    let free = system.available_memory();
    let system_figure = (free > 0).then_some((free, MemorySource::System));
    let group = system
        .cgroup_limits()
        .filter(|g| g.total_memory < system.total_memory())
        .map(|g| (g.total_memory.saturating_sub(g.rss), MemorySource::ControlGroup));
    match (system_figure, group) {
        (Some(s), Some(g)) => Some(if g.0 < s.0 { g } else { s }),
        (s, g) => s.or(g),
    }
}

fn limit_from_variable() -> Result<Option<u64>, BlockTriError> {
    match std::env::var(LIMIT_VARIABLE) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(v)) => Err(BlockTriError::MemoryLimit(v.to_string_lossy().into_owned())),
        Ok(v) if v.trim().is_empty() => Ok(None),
        Ok(v) => parse_size(&v).map(Some).ok_or(BlockTriError::MemoryLimit(v)),
    }
}

/// `"8G"` -> 8 GiB, `"8GB"` -> 8e9, `"123"` -> 123 bytes; `None` for anything else, zero,
/// or beyond `u64`.
fn parse_size(text: &str) -> Option<u64> {
    let text = text.trim();
    let split = text.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    if number.is_empty() || number.starts_with('.') || number.ends_with('.') {
        return None;
    }
    let value: f64 = number.parse().ok()?;
    let scale: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kib" => 1024.0,
        "m" | "mib" => 1024f64.powi(2),
        "g" | "gib" => 1024f64.powi(3),
        "t" | "tib" => 1024f64.powi(4),
        "kb" => 1e3,
        "mb" => 1e6,
        "gb" => 1e9,
        "tb" => 1e12,
        _ => return None,
    };
    let bytes = (value * scale).round();
    (bytes >= 1.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_in_binary_and_decimal_units() {
        let cases = [
            ("123", Some(123)),
            (" 500M ", Some(500 << 20)),
            ("8G", Some(8 << 30)),
            ("8g", Some(8 << 30)),
            ("1.5GiB", Some(3 << 29)),
            ("8GB", Some(8_000_000_000)),
            ("2 TB", Some(2_000_000_000_000)),
            ("64kB", Some(64_000)),
            ("64K", Some(65_536)),
            ("1b", Some(1)),
            ("0", None),
            ("0.4", None),
            ("-1G", None),
            ("G", None),
            (".5G", None),
            ("5.G", None),
            ("1.2.3G", None),
            ("8 gigabytes", None),
            ("1e9", None),
            ("99999999999T", None),
        ];
        for (text, expected) in cases {
            assert_eq!(parse_size(text), expected, "{text:?}");
        }
    }

    #[test]
    fn a_request_beyond_the_figure_is_refused_with_both() {
        let what = || "the thing".to_string();
        assert_eq!(within(9, Some((9, MemorySource::Variable)), what), Ok(()));
        assert_eq!(within(u64::MAX, None, what), Ok(()));
        let e = within(2_500_000_001, Some((2_400_000_000, MemorySource::System)), what).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the thing would take 2.5 GB of memory, more than the 2.4 GB available (the system's available memory; \
             SPACETIME_MEMORY_LIMIT replaces that figure)"
        );
    }

    #[test]
    fn bytes_print_in_decimal_units() {
        let cases = [
            (0, "0 B"),
            (999, "999 B"),
            (1_000, "1.0 kB"),
            (2_500_000, "2.5 MB"),
            (25_123_456_789, "25.1 GB"),
            (3_000_000_000_000, "3.0 TB"),
        ];
        for (b, text) in cases {
            assert_eq!(Bytes(b).to_string(), text);
        }
    }

    #[test]
    fn the_system_reports_a_figure_below_its_total_memory() {
        // Linux, macOS and Windows all report one; it cannot exceed the machine's memory.
        let Some((bytes, source)) = from_system() else { panic!("no available memory reported") };
        let mut system = sysinfo::System::new();
        system.refresh_memory();
        assert!(bytes > 0 && bytes <= system.total_memory(), "{bytes} of {} ({source})", system.total_memory());
    }
}

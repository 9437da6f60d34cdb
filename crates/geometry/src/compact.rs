//! Numbers in messages and text files: the shortest digits that read back to the same
//! `f64`, in exponent form outside `[1e-5, 1e16)` (`1e300`, not 301 digits).

/// Formats an `f64` with the shortest round-trip digits, in exponent form when that is
/// shorter than plain digits (Rust's `Display` never uses an exponent).
///
/// ```
/// use spacetime_geometry::Compact;
/// assert_eq!(Compact(1e300).to_string(), "1e300");
/// assert_eq!(Compact(0.25).to_string(), "0.25");
/// assert_eq!(Compact(-2.5e-300).to_string(), "-2.5e-300");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compact(pub f64);

impl std::fmt::Display for Compact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-5..1e16).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

//! Numbers as people read them in messages: `1e300` as `1e300`, not as 301 digits.

/// `value` in plain notation where that is short, else in scientific notation.
pub fn readable(value: f64) -> String {
    let magnitude = value.abs();
    if value.is_finite() && magnitude != 0.0 && !(1e-4..1e9).contains(&magnitude) {
        format!("{value:.3e}").replace(".000e", "e")
    } else {
        format!("{value}")
    }
}

/// A size in bytes as kB, MB, GB or TB.
pub fn bytes_text(bytes: f64) -> String {
    let units = [("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)];
    match units.iter().find(|(_, scale)| bytes >= *scale) {
        Some((unit, scale)) => format!("{:.1} {unit}", bytes / scale),
        None => format!("{bytes:.0} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_and_tiny_numbers_are_written_short() {
        assert_eq!(readable(1e300), "1e300");
        assert_eq!(readable(-2.5e200), "-2.500e200");
        assert_eq!(readable(1.5), "1.5");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(f64::INFINITY), "inf");
        assert_eq!(bytes_text(416e9), "416.0 GB");
        assert_eq!(bytes_text(12.0), "12 bytes");
    }
}

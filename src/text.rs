//! Readable numbers for user-facing text (messages, `Display` impls, tables, captions):
//! significant digits, plain decimals from 1e-3 to 1e6 and a short exponent (`1.2e-5`)
//! otherwise, trailing zeros cut and never a negative zero. Files (JSON, CSV) keep their
//! exact round-trip formats; this is for text a person reads.

/// `x` with four significant digits: `-8.694967` prints as `-8.695`, `1e6` as `1e6`.
pub fn readable(x: f64) -> String {
    num(x, 4)
}

/// Smallest magnitude written as a plain decimal.
const PLAIN_MIN: f64 = 1e-3;
/// Magnitudes from here on are written with an exponent.
const PLAIN_MAX: f64 = 1e6;

/// `x` to `sig` significant digits (at least 1), trailing zeros dropped: `973.254`,
/// `-8.694967`, `0.001422`, `1.2e-5`, `3.3e8`, `0`.
pub fn num(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return nonfinite(x);
    }
    if x == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1);
    // Round first, then choose the form from the rounded exponent (999.96 -> 1000).
    let sci = format!("{:.*e}", sig - 1, x);
    let (mantissa, exp) = sci.split_once('e').expect("`e` format has an exponent");
    let exp: i32 = exp.parse().expect("`e` format has an integer exponent");
    let rounded: f64 = sci.parse().expect("`e` format parses back");
    if (PLAIN_MIN..PLAIN_MAX).contains(&rounded.abs()) {
        let decimals = (sig as i32 - 1 - exp).max(0) as usize;
        trim(&format!("{rounded:.decimals$}"))
    } else {
        format!("{}e{exp}", trim(mantissa))
    }
}

/// `x` with exactly `decimals` decimals, for aligned table columns; a value that rounds to
/// zero is written without a sign (`0.0000`, not `-0.0000`).
pub fn fixed(x: f64, decimals: usize) -> String {
    if !x.is_finite() {
        return nonfinite(x);
    }
    let s = format!("{x:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

/// `x` exactly: the shortest text that reads back as `x` (`0.30000000000000004`, `1e308`,
/// `9.223372036854776e18`), plain from 1e-3 to 1e6 and with an exponent otherwise; for
/// values a user gave (overrides, rejected inputs), which must be quoted as they are.
pub fn exact(x: f64) -> String {
    if !x.is_finite() {
        return nonfinite(x);
    }
    if x == 0.0 {
        "0".into()
    } else if (PLAIN_MIN..PLAIN_MAX).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Values joined by `, ` with [`num`].
pub fn list(xs: &[f64], sig: usize) -> String {
    xs.iter()
        .map(|&x| num(x, sig))
        .collect::<Vec<_>>()
        .join(", ")
}

fn nonfinite(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

/// Drop trailing zeros after a decimal point (and the point itself).
fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moderate_magnitudes_are_plain_decimals() {
        assert_eq!(num(973.2541, 6), "973.254");
        assert_eq!(num(-8.694967, 7), "-8.694967");
        assert_eq!(num(0.001422, 4), "0.001422");
        assert_eq!(num(0.5, 4), "0.5");
        assert_eq!(num(1000.0, 4), "1000");
        assert_eq!(num(999.96, 4), "1000");
        assert_eq!(num(123456.0, 3), "123000");
    }

    #[test]
    fn small_and_large_magnitudes_use_a_short_exponent() {
        assert_eq!(num(1.2e-5, 2), "1.2e-5");
        assert_eq!(num(1.0e-6, 3), "1e-6");
        assert_eq!(num(-7.5e-11, 2), "-7.5e-11");
        assert_eq!(num(3.3e8, 3), "3.3e8");
        assert_eq!(num(1.5e106, 2), "1.5e106");
        // Rounding decides the form: 0.00099996 rounds to 1.00e-3, a plain decimal.
        assert_eq!(num(0.00099996, 3), "0.001");
    }

    #[test]
    fn zero_has_no_sign_and_non_finite_values_are_named() {
        assert_eq!(num(0.0, 4), "0");
        assert_eq!(num(-0.0, 4), "0");
        assert_eq!(num(f64::NAN, 4), "NaN");
        assert_eq!(num(f64::NEG_INFINITY, 4), "-inf");
        assert_eq!(fixed(-0.00001, 4), "0.0000");
        assert_eq!(fixed(-0.0014, 4), "-0.0014");
        assert_eq!(fixed(0.5447, 4), "0.5447");
        assert_eq!(list(&[0.41749, 0.0], 4), "0.4175, 0");
    }

    #[test]
    fn exact_values_are_the_shortest_round_trip() {
        assert_eq!(exact(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(exact(1e308), "1e308");
        assert_eq!(exact(9223372036854775808.0), "9.223372036854776e18");
        assert_eq!(exact(1.5e7), "1.5e7");
        assert_eq!(exact(-0.0), "0");
        assert_eq!(exact(0.001), "0.001");
        assert_eq!(exact(f64::INFINITY), "inf");
        for x in [0.1, 1.0 / 3.0, 6.02214076e23, 5e-324, -123456.789] {
            assert_eq!(exact(x).parse::<f64>().unwrap(), x);
        }
    }

    #[test]
    fn four_significant_digits_no_negative_zero() {
        assert_eq!(readable(-8.694967), "-8.695");
        assert_eq!(readable(0.39), "0.39");
        assert_eq!(readable(1e6), "1e6");
        assert_eq!(readable(2.5e-7), "2.5e-7");
        assert_eq!(readable(-0.0), "0");
        assert_eq!(readable(1300.0), "1300");
        assert_eq!(readable(f64::NAN), "NaN");
    }
}

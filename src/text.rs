//! Readable numbers for user-facing text (messages, `Display` impls): four significant
//! digits, plain notation from 1e-3 to 1e6 and scientific beyond, trailing zeros cut and
//! never a negative zero, so `-8.694967` prints as `-8.695` and `1e6` as `1e6`.

/// `x` with four significant digits (see the module docs).
pub fn readable(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    let a = x.abs();
    let s = if a == 0.0 {
        "0".to_string()
    } else if (1e-3..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        trim(&format!("{x:.decimals$}"))
    } else {
        let e = format!("{x:.3e}");
        let (m, exp) = e.split_once('e').expect("scientific notation");
        format!("{}e{exp}", trim(m))
    };
    // A value that rounds to zero prints without a sign.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// Cut trailing zeros of a decimal fraction (and a bare trailing point).
fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::readable;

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

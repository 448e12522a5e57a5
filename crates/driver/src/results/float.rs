//! Numbers in result files, written as Python's `repr` writes them: the shortest string that
//! reads back to the same double, positional from 1e-4 up to 1e16 and with an exponent outside.
//! Both engines then write the same text for the same number, so a plain diff of two result
//! files shows only real differences.

/// `repr(x)` of a Python float.
pub fn repr(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return if x.is_sign_negative() { "-0.0".into() } else { "0.0".into() };
    }
    // Rust's `{:e}` gives the shortest round-trip digits: "-2.3492315519647713e-2".
    let e = format!("{x:e}");
    let (mantissa, exp) = e.split_once('e').expect("an exponent");
    let exp: i32 = exp.parse().expect("an integer exponent");
    let (sign, mantissa) = mantissa.strip_prefix('-').map_or(("", mantissa), |m| ("-", m));
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if (-4..16).contains(&exp) {
        // Positional: the decimal point after digit exp + 1 (padding with zeros either side).
        let point = exp + 1;
        let s = if point <= 0 {
            format!("0.{}{digits}", "0".repeat((-point) as usize))
        } else if point as usize >= digits.len() {
            format!("{digits}{}.0", "0".repeat(point as usize - digits.len()))
        } else {
            format!("{}.{}", &digits[..point as usize], &digits[point as usize..])
        };
        format!("{sign}{s}")
    } else {
        let m = if digits.len() == 1 { digits } else { format!("{}.{}", &digits[..1], &digits[1..]) };
        let esign = if exp < 0 { '-' } else { '+' };
        format!("{sign}{m}e{esign}{:02}", exp.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::repr;

    /// Against what Python 3 prints for each (checked with `python3 -c 'print(repr(x))'`).
    #[test]
    fn as_python_repr_writes_them() {
        let cases = [
            (0.023492315519647713, "0.023492315519647713"),
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (100.0, "100.0"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (1.5e300, "1.5e+300"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (5.1341784455545835e-08, "5.1341784455545835e-08"),
            (10730422.22334717, "10730422.22334717"),
            (-9.999999999999593e-06, "-9.999999999999593e-06"),
            (123456789012345680.0, "1.2345678901234568e+17"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (f64::NAN, "nan"),
            (f64::MIN_POSITIVE, "2.2250738585072014e-308"),
            (5e-324, "5e-324"),
        ];
        for (x, want) in cases {
            assert_eq!(repr(x), want, "{x:e}");
            if x.is_finite() {
                assert_eq!(repr(x).parse::<f64>().unwrap().to_bits(), x.to_bits(), "round trip of {want}");
            }
        }
    }
}

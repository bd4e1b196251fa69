//! Fast number formatting for the large text outputs (schedules, OBJ files), into byte
//! buffers (only ASCII is written).
//!
//! [`push_fixed`] writes exactly what `format!("{:.N}", x)` writes and [`push_sci`] exactly
//! what `format!("{:.N}e", x)` writes, byte for byte: the common case is scaled to an integer
//! and written digit by digit, and any value where that could round differently from the
//! correctly rounded decimal (close to a half, very large or very small, not finite) is
//! handed to the standard formatter. The standard formatter's exact mode was most of the
//! time of a 250,000-row panel schedule.

use std::io::Write as _;

/// Powers of ten that are exact in an `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Largest scaled value taken on the fast path: its rounding error in the product (below
/// 2^43 × 2^-53 ≈ 1e-3) cannot move it across a rounding boundary outside the guard band.
const FAST_LIMIT: f64 = 8.0e12;

/// Half-width of the band around a half where the fast path defers to the standard formatter.
const GUARD: f64 = 4.0e-3;

/// Digit pairs `00`..`99`, for writing two digits at a time.
const PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// Bytes a number is written into, right to left, before one copy into the output.
const ROOM: usize = 48;

/// Writes `v` into `buf` ending at `end` with at least `min_digits` digits (zero-padded);
/// returns where the digits start.
fn digits_before(buf: &mut [u8; ROOM], end: usize, mut v: u64, min_digits: usize) -> usize {
    let mut k = end;
    while v >= 100 {
        let pair = (v % 100) as usize * 2;
        v /= 100;
        k -= 2;
        buf[k..k + 2].copy_from_slice(&PAIRS[pair..pair + 2]);
    }
    if v >= 10 {
        let pair = v as usize * 2;
        k -= 2;
        buf[k..k + 2].copy_from_slice(&PAIRS[pair..pair + 2]);
    } else {
        k -= 1;
        buf[k] = b'0' + v as u8;
    }
    while end - k < min_digits {
        k -= 1;
        buf[k] = b'0';
    }
    k
}

/// Appends the decimal digits of `v`.
pub fn push_uint(out: &mut Vec<u8>, v: u64) {
    let mut buf = [0u8; ROOM];
    let k = digits_before(&mut buf, ROOM, v, 1);
    out.extend_from_slice(&buf[k..]);
}

/// Appends `i / 10^decimals` with `decimals` decimals, signed, then `tail`.
fn push_scaled(out: &mut Vec<u8>, negative: bool, i: u64, decimals: usize, tail: &[u8]) {
    let mut buf = [0u8; ROOM];
    let end = ROOM - tail.len();
    buf[end..].copy_from_slice(tail);
    let mut k = end;
    let p = POW10[decimals] as u64;
    if decimals > 0 {
        k = digits_before(&mut buf, k, i % p, decimals);
        k -= 1;
        buf[k] = b'.';
    }
    k = digits_before(&mut buf, k, i / p, 1);
    if negative {
        k -= 1;
        buf[k] = b'-';
    }
    out.extend_from_slice(&buf[k..]);
}

/// Appends `x` as `format!("{:.decimals$}", x)` would.
pub fn push_fixed(out: &mut Vec<u8>, x: f64, decimals: usize) {
    match fixed_digits(x, decimals) {
        Some(i) => push_scaled(out, x.is_sign_negative(), i, decimals, b""),
        None => {
            let _ = write!(out, "{x:.decimals$}");
        }
    }
}

/// `|x| × 10^decimals` rounded, where that is certainly the correctly rounded decimal.
fn fixed_digits(x: f64, decimals: usize) -> Option<u64> {
    // Up to 15 decimals keep the written number within the buffer.
    if decimals > 15 || !x.is_finite() {
        return None;
    }
    let scaled = x.abs() * POW10[decimals];
    if scaled >= FAST_LIMIT {
        return None;
    }
    round_clear(scaled)
}

/// `v` (non-negative, below 2^53) rounded half away from zero, unless it lies within the
/// guard band of a half. `v - trunc(v)` is exact, so no library rounding call is needed.
fn round_clear(v: f64) -> Option<u64> {
    let whole = v as u64;
    let frac = v - whole as f64;
    if (frac - 0.5).abs() < GUARD {
        return None;
    }
    Some(if frac > 0.5 { whole + 1 } else { whole })
}

/// Appends `x` as `format!("{:.decimals$e}", x)` would (`1.234e-5`, `0.000e0`, `-2.500e3`).
pub fn push_sci(out: &mut Vec<u8>, x: f64, decimals: usize) {
    match sci_digits(x, decimals) {
        Some((m, exp)) => {
            // The exponent: `e`, a sign when negative, its digits.
            let mut tail = [0u8; 8];
            let mut t = 0;
            tail[t] = b'e';
            t += 1;
            if exp < 0 {
                tail[t] = b'-';
                t += 1;
            }
            let mut digits = [0u8; ROOM];
            let k = digits_before(&mut digits, ROOM, u64::from(exp.unsigned_abs()), 1);
            for &d in &digits[k..] {
                tail[t] = d;
                t += 1;
            }
            push_scaled(out, x.is_sign_negative(), m, decimals, &tail[..t]);
        }
        None => {
            let _ = write!(out, "{x:.decimals$e}");
        }
    }
}

/// The mantissa scaled to `decimals + 1` digits, rounded, and the decimal exponent, where
/// they are certainly the correctly rounded ones.
fn sci_digits(x: f64, decimals: usize) -> Option<(u64, i32)> {
    // Up to 12 significant digits keep the scaled mantissa far below FAST_LIMIT.
    if decimals > 11 || !x.is_finite() || x == 0.0 {
        return None;
    }
    let a = x.abs();
    if !a.is_normal() {
        return None;
    }
    let exp = a.log10().floor() as i32;
    // One exact multiplication or division by a power of ten.
    let shift = decimals as i32 - exp;
    let scaled = match usize::try_from(shift) {
        Ok(k) if k < POW10.len() => a * POW10[k],
        Ok(_) => return None,
        Err(_) => match usize::try_from(-shift) {
            Ok(k) if k < POW10.len() => a / POW10[k],
            _ => return None,
        },
    };
    // A log10 one off, or a mantissa that rounds up to the next power of ten: the slow way.
    if !(scaled >= POW10[decimals] && scaled < POW10[decimals + 1] - 1.0) {
        return None;
    }
    Some((round_clear(scaled)?, exp))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift), so the test needs no dependency.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    fn check(x: f64) {
        for d in 0..=8 {
            let mut s = Vec::new();
            push_fixed(&mut s, x, d);
            assert_eq!(
                s,
                format!("{x:.d$}").as_bytes(),
                "fixed {x:e} with {d} decimals"
            );
            let mut s = Vec::new();
            push_sci(&mut s, x, d);
            assert_eq!(
                s,
                format!("{x:.d$e}").as_bytes(),
                "scientific {x:e} with {d} decimals"
            );
        }
    }

    #[test]
    fn special_values_match_the_standard_formatter() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            0.125,
            0.0005,
            0.00049999999999999,
            9.9995,
            9.99949999,
            99999.99999,
            1e-300,
            5e-324,
            -5e-324,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e12,
            8e12,
            123_456_789.123_456_79,
            0.1 + 0.2,
            1.0 / 3.0,
            2.0 / 3.0,
            9.5e-5,
            9.9996e-5,
        ] {
            check(x);
        }
    }

    #[test]
    fn random_values_match_the_standard_formatter() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        for _ in 0..20_000 {
            // Random bit patterns over a wide range of exponents, and values on a fine
            // decimal grid (the half-way cases a scaled product gets wrong).
            let bits = rng.next();
            let x = f64::from_bits(bits);
            check(x);
            let m = (rng.next() % 2_000_000_000) as f64 - 1e9;
            let e = (rng.next() % 12) as i32;
            check(m / 10f64.powi(e));
            check((m + 0.5) / 10f64.powi(e));
        }
    }
}

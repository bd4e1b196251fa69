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

/// A number being written: digits gathered on the stack, appended in one copy.
struct Digits {
    buf: [u8; 64],
    len: usize,
}

impl Digits {
    fn new() -> Digits {
        Digits {
            buf: [0; 64],
            len: 0,
        }
    }

    fn push(&mut self, b: u8) {
        if self.len < self.buf.len() {
            self.buf[self.len] = b;
            self.len += 1;
        }
    }

    /// The decimal digits of `v`.
    fn uint(&mut self, mut v: u64) {
        let mut tmp = [0u8; 20];
        let mut k = tmp.len();
        loop {
            k -= 1;
            tmp[k] = b'0' + (v % 10) as u8;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        for &b in &tmp[k..] {
            self.push(b);
        }
    }

    /// `v` with exactly `digits` digits, zero-padded on the left (`v < 10^digits`).
    fn padded(&mut self, mut v: u64, digits: usize) {
        let start = self.len;
        for _ in 0..digits {
            self.push(b'0');
        }
        for k in (start..self.len).rev() {
            self.buf[k] = b'0' + (v % 10) as u8;
            v /= 10;
        }
    }

    fn done(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.buf[..self.len]);
    }
}

/// Appends the decimal digits of `v`.
pub fn push_uint(out: &mut Vec<u8>, v: u64) {
    let mut d = Digits::new();
    d.uint(v);
    d.done(out);
}

/// Appends `x` as `format!("{:.decimals$}", x)` would.
pub fn push_fixed(out: &mut Vec<u8>, x: f64, decimals: usize) {
    let mut d = Digits::new();
    if try_fixed(&mut d, x, decimals) {
        d.done(out);
    } else {
        let _ = write!(out, "{x:.decimals$}");
    }
}

fn try_fixed(s: &mut Digits, x: f64, decimals: usize) -> bool {
    if decimals >= POW10.len() || !x.is_finite() {
        return false;
    }
    let a = x.abs();
    let scaled = a * POW10[decimals];
    if scaled >= FAST_LIMIT {
        return false;
    }
    let floor = scaled.floor();
    if (scaled - floor - 0.5).abs() < GUARD {
        return false;
    }
    let i = scaled.round() as u64;
    if x.is_sign_negative() {
        s.push(b'-');
    }
    let p = POW10[decimals] as u64;
    s.uint(i / p);
    if decimals > 0 {
        s.push(b'.');
        s.padded(i % p, decimals);
    }
    true
}

/// Appends `x` as `format!("{:.decimals$e}", x)` would (`1.234e-5`, `0.000e0`, `-2.500e3`).
pub fn push_sci(out: &mut Vec<u8>, x: f64, decimals: usize) {
    let mut d = Digits::new();
    if try_sci(&mut d, x, decimals) {
        d.done(out);
    } else {
        let _ = write!(out, "{x:.decimals$e}");
    }
}

fn try_sci(s: &mut Digits, x: f64, decimals: usize) -> bool {
    // Up to 12 significant digits keep the scaled mantissa far below FAST_LIMIT.
    if decimals > 11 || !x.is_finite() || x == 0.0 {
        return false;
    }
    let a = x.abs();
    if !a.is_normal() {
        return false;
    }
    let exp = a.log10().floor() as i32;
    // The mantissa scaled to an integer of decimals + 1 digits: one exact multiplication or
    // division by a power of ten.
    let shift = decimals as i32 - exp;
    let scaled = match usize::try_from(shift) {
        Ok(k) if k < POW10.len() => a * POW10[k],
        Ok(_) => return false,
        Err(_) => match usize::try_from(-shift) {
            Ok(k) if k < POW10.len() => a / POW10[k],
            _ => return false,
        },
    };
    let lo = POW10[decimals];
    let hi = POW10[decimals + 1];
    // A log10 one off, or a mantissa that rounds up to the next power of ten: the slow way.
    if !(scaled >= lo && scaled < hi - 1.0) {
        return false;
    }
    let floor = scaled.floor();
    if (scaled - floor - 0.5).abs() < GUARD {
        return false;
    }
    let m = scaled.round() as u64;
    if x.is_sign_negative() {
        s.push(b'-');
    }
    let p = lo as u64;
    s.uint(m / p);
    if decimals > 0 {
        s.push(b'.');
        s.padded(m % p, decimals);
    }
    s.push(b'e');
    if exp < 0 {
        s.push(b'-');
    }
    s.uint(u64::from(exp.unsigned_abs()));
    true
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
            123456789.123456789,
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

//! Sums of reals that do not depend on the order of their terms: each term is added
//! exactly into a long fixed-point accumulator (Kulisch & Miranker 1986), and the total
//! is rounded once, to nearest. Partial sums over any split of the terms (threads,
//! ranks) combine to the same bits, so a sum over particles owned by several ranks needs
//! one short message per rank, not every term.

use crate::Real;

/// 32-bit digits from 2^-1074 (the smallest subnormal) past 2^1024, with room for carries.
const DIGITS: usize = 70;
/// Digits, then the counts of +∞, −∞ and NaN terms.
const WORDS: usize = DIGITS + 3;
/// Adds between carry passes: each add puts under 2^32 into a digit, so an i64 digit
/// holds 2^30 of them with room to spare.
const ADDS_BETWEEN_CARRIES: u32 = 1 << 30;

/// The exact sum of the terms added so far.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExactSum {
    digits: [i64; DIGITS],
    adds: u32,
    /// How many +∞, −∞ and NaN terms were added (their float sum follows from these).
    special_counts: [i64; 3],
}

impl Default for ExactSum {
    fn default() -> Self {
        ExactSum { digits: [0; DIGITS], adds: 0, special_counts: [0; 3] }
    }
}

impl ExactSum {
    /// The exact sum of `terms`.
    pub fn of<'a>(terms: impl IntoIterator<Item = &'a Real>) -> ExactSum {
        let mut sum = ExactSum::default();
        for &t in terms {
            sum.add(t);
        }
        sum
    }

    /// Adds `x` exactly.
    pub fn add(&mut self, x: Real) {
        if !x.is_finite() {
            let kind = if x.is_nan() { 2 } else { usize::from(x < 0.0) };
            self.special_counts[kind] += 1;
            return;
        }
        if x == 0.0 {
            return;
        }
        let bits = x.to_bits();
        let exponent = ((bits >> 52) & 0x7ff) as i64;
        let fraction = bits & ((1 << 52) - 1);
        // x = ±mantissa · 2^(offset − 1074), with offset ≥ 0.
        let (mantissa, offset) = if exponent == 0 { (fraction, 0) } else { (fraction | (1 << 52), exponent - 1) };
        let (digit, shift) = ((offset / 32) as usize, offset % 32);
        let wide = (mantissa as u128) << shift;
        let sign = if x < 0.0 { -1 } else { 1 };
        for k in 0..3 {
            self.digits[digit + k] += sign * ((wide >> (32 * k)) & 0xffff_ffff) as i64;
        }
        self.adds += 1;
        if self.adds == ADDS_BETWEEN_CARRIES {
            self.carry();
        }
    }

    /// Adds another partial sum exactly.
    pub fn merge(&mut self, other: &ExactSum) {
        let (mut a, mut b) = (self.clone(), other.clone());
        a.carry();
        b.carry();
        for (d, e) in a.digits.iter_mut().zip(&b.digits) {
            *d += e;
        }
        for (c, d) in a.special_counts.iter_mut().zip(&b.special_counts) {
            *c += d;
        }
        a.adds = 0;
        *self = a;
    }

    /// Carries so that every digit but the top one lies in [0, 2^32); the top one keeps
    /// the sign.
    fn carry(&mut self) {
        let mut carry = 0i64;
        for d in self.digits[..DIGITS - 1].iter_mut() {
            let v = *d + carry;
            *d = v & 0xffff_ffff;
            carry = v >> 32;
        }
        self.digits[DIGITS - 1] += carry;
        self.adds = 0;
    }

    /// The sum rounded to the nearest real (ties to even).
    pub fn value(&self) -> Real {
        match self.special_counts {
            [0, 0, 0] => {}
            [_, 0, 0] => return Real::INFINITY,
            [0, _, 0] => return Real::NEG_INFINITY,
            _ => return Real::NAN,
        }
        let mut sum = self.clone();
        sum.carry();
        let negative = sum.digits[DIGITS - 1] < 0;
        if negative {
            for d in sum.digits.iter_mut() {
                *d = -*d;
            }
            sum.carry();
        }
        let Some(top) = sum.digits.iter().rposition(|&d| d != 0) else { return 0.0 };
        // The top three digits (96 bits, far more than 53), with every lower bit folded
        // into the lowest one (a sticky bit), round as the whole number would.
        let low = top.saturating_sub(2);
        let mut wide = 0u128;
        for k in (low..=top).rev() {
            wide = (wide << 32) | sum.digits[k] as u128;
        }
        if sum.digits[..low].iter().any(|&d| d != 0) {
            wide |= 1;
        }
        let magnitude = scale(wide as Real, 32 * low as i32 - 1074);
        if negative { -magnitude } else { magnitude }
    }

    /// The accumulator as integers whose entrywise sum over several accumulators is
    /// their exact total's ([`ExactSum::from_words`]): the digits, carried (each under
    /// 2^32, so 2^31 of them add without overflow), then counts of +∞, −∞ and NaN terms.
    /// How ranks combine partial sums: one all-reduce of [`ExactSum::WORDS`] integers.
    pub fn to_words(&self) -> Vec<i64> {
        let mut sum = self.clone();
        sum.carry();
        let mut words = sum.digits.to_vec();
        words.extend_from_slice(&sum.special_counts);
        words
    }

    /// The accumulator of [`ExactSum::to_words`] (or of an entrywise sum of such words).
    pub fn from_words(words: &[i64]) -> ExactSum {
        let mut sum = ExactSum::default();
        sum.digits.copy_from_slice(&words[..DIGITS]);
        sum.special_counts.copy_from_slice(&words[DIGITS..WORDS]);
        sum
    }

    /// Integers that [`ExactSum::to_words`] writes.
    pub const WORDS: usize = WORDS;
}

/// x · 2^power, in steps that stay within the normal range.
fn scale(mut x: Real, mut power: i32) -> Real {
    while power > 1000 {
        x *= Real::powi(2.0, 1000);
        power -= 1000;
    }
    while power < -1000 {
        x *= Real::powi(2.0, -1000);
        power += 1000;
    }
    x * Real::powi(2.0, power)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact where float sums are not, the same in any order and over any split, and
    /// correctly rounded.
    #[test]
    fn sums_are_exact_and_do_not_depend_on_order() {
        assert_eq!(ExactSum::of(&[1e16, 1.0, -1e16]).value(), 1.0);
        assert_eq!(ExactSum::of(&[0.1, 0.2]).value(), 0.30000000000000004);
        assert_eq!(ExactSum::of(&Vec::<Real>::new()).value(), 0.0);
        assert_eq!(ExactSum::of(&[-2.5, 0.5]).value(), -2.0);
        assert_eq!(ExactSum::of(&[5e-324, 5e-324]).value(), 1e-323);
        assert_eq!(ExactSum::of(&[1e308, 1e308, -1e308]).value(), 1e308);
        // Ties round to even: 2^53 + 1 lies halfway between 2^53 and 2^53 + 2.
        let two53 = 9007199254740992.0;
        assert_eq!(ExactSum::of(&[two53, 1.0]).value(), two53);
        assert_eq!(ExactSum::of(&[two53, 1.0, 1e-300]).value(), two53 + 2.0, "the sticky bit breaks the tie");
        assert!(ExactSum::of(&[1.0, Real::NAN]).value().is_nan());
        assert_eq!(ExactSum::of(&[1.0, Real::INFINITY]).value(), Real::INFINITY);
        assert!(ExactSum::of(&[Real::NEG_INFINITY, Real::INFINITY]).value().is_nan());

        let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let terms: Vec<Real> = (0..5000)
            .map(|_| {
                let r = next();
                let magnitude = (r % 1000) as Real / 1000.0 * 10f64.powi((r >> 10) as i32 % 40 - 20);
                if r & (1 << 20) == 0 { magnitude } else { -magnitude }
            })
            .collect();
        let whole = ExactSum::of(&terms).value();
        let mut reversed = terms.clone();
        reversed.reverse();
        assert_eq!(whole.to_bits(), ExactSum::of(&reversed).value().to_bits());
        for split in [1, 7, 2500, 4999] {
            let mut a = ExactSum::of(&terms[..split]);
            let b = ExactSum::from_words(&ExactSum::of(&terms[split..]).to_words());
            a.merge(&b);
            // Words added entrywise, as an all-reduce adds them, give the same total.
            let mut words = ExactSum::of(&terms[..split]).to_words();
            for (w, v) in words.iter_mut().zip(ExactSum::of(&terms[split..]).to_words()) {
                *w += v;
            }
            assert_eq!(whole.to_bits(), ExactSum::from_words(&words).value().to_bits());
            assert_eq!(whole.to_bits(), a.value().to_bits(), "split at {split}");
        }
        // Against a reference of twice the working precision: the float sum in sorted
        // magnitude order with Kahan-Babuška compensation lands within one unit.
        let (mut s, mut c) = (0.0f64, 0.0f64);
        let mut sorted = terms.clone();
        sorted.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        for &t in &sorted {
            let u = s + t;
            c += if s.abs() >= t.abs() { (s - u) + t } else { (t - u) + s };
            s = u;
        }
        assert!((whole - (s + c)).abs() <= whole.abs() * Real::EPSILON, "{whole} against {}", s + c);
    }
}

//! PCG32 (O'Neill 2014, "PCG: A Family of Simple Fast Space-Efficient
//! Statistically Good Algorithms for Random Number Generation"), the
//! XSH-RR output function over a 64-bit LCG, with O(log n) jump-ahead.

const MULT: u64 = 0x5851_f42d_4c95_7f2d;
const DEFAULT_STATE: u64 = 0x853c_49e6_748f_ea9b;
const DEFAULT_STREAM: u64 = 0xda3e_39cb_94b9_5bdb;

/// A PCG32 generator: 64-bit state, one of 2^63 streams.
#[derive(Clone, Debug)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Default for Pcg32 {
    fn default() -> Self {
        Pcg32 {
            state: DEFAULT_STATE,
            inc: DEFAULT_STREAM,
        }
    }
}

impl Pcg32 {
    /// The generator of stream `sequence` started from `seed` (PCG's
    /// `pcg32_srandom_r`).
    pub fn new(sequence: u64, seed: u64) -> Self {
        let mut rng = Pcg32 {
            state: 0,
            inc: (sequence << 1) | 1,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(seed);
        rng.next_u32();
        rng
    }

    /// The next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// A uniform float in [0, 1): the top 24 bits, so 1 is never returned.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Advances the generator by `delta` steps in O(log delta) (Brown 1994,
    /// "Random number generation with arbitrary strides").
    pub fn advance(&mut self, mut delta: u64) {
        if delta <= 2 {
            // The same affine map mod 2^64, a step at a time: cheaper than
            // the doubling loop below for a sample stream's short skips.
            for _ in 0..delta {
                self.state = self.state.wrapping_mul(MULT).wrapping_add(self.inc);
            }
            return;
        }
        let (mut cur_mult, mut cur_plus) = (MULT, self.inc);
        let (mut acc_mult, mut acc_plus) = (1u64, 0u64);
        while delta > 0 {
            if delta & 1 == 1 {
                acc_mult = acc_mult.wrapping_mul(cur_mult);
                acc_plus = acc_plus.wrapping_mul(cur_mult).wrapping_add(cur_plus);
            }
            cur_plus = cur_mult.wrapping_add(1).wrapping_mul(cur_plus);
            cur_mult = cur_mult.wrapping_mul(cur_mult);
            delta >>= 1;
        }
        self.state = acc_mult.wrapping_mul(self.state).wrapping_add(acc_plus);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_output() {
        // The first outputs of pcg32-demo's `pcg32_srandom_r(&rng, 42u, 54u)`.
        let mut rng = Pcg32::new(54, 42);
        let expected = [
            0xa15c02b7u32,
            0x7b47f409,
            0xba1d3330,
            0x83d2f293,
            0xbfa4784b,
            0xcbed606e,
        ];
        for e in expected {
            assert_eq!(rng.next_u32(), e);
        }
    }

    #[test]
    fn advance_matches_stepping() {
        let mut a = Pcg32::new(7, 11);
        let mut b = a.clone();
        for _ in 0..1000 {
            a.next_u32();
        }
        b.advance(1000);
        assert_eq!(a.next_u32(), b.next_u32());
        // The short skips that step instead of jumping.
        for delta in 0..6 {
            let mut c = a.clone();
            let mut d = a.clone();
            for _ in 0..delta {
                c.next_u32();
            }
            d.advance(delta);
            assert_eq!(c.next_u32(), d.next_u32(), "{delta}");
        }
    }
}

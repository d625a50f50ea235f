//! PCG32 (O'Neill 2014, "PCG: A Family of Simple Fast Space-Efficient
//! Statistically Good Algorithms for Random Number Generation"), the
//! XSH-RR output function over a 64-bit LCG, with O(log n) jump-ahead.

const MULT: u64 = 0x5851_f42d_4c95_7f2d;
const DEFAULT_STATE: u64 = 0x853c_49e6_748f_ea9b;
const DEFAULT_STREAM: u64 = 0xda3e_39cb_94b9_5bdb;

/// `MULT^k` and `1 + MULT + ... + MULT^(k-1)`, k = 0..8: k steps take the
/// state `s` to `a_k s + g_k inc` (the LCG's affine map composed k times).
#[cfg(target_arch = "x86_64")]
const JUMP: ([u64; 8], [u64; 8]) = {
    let (mut a, mut g) = ([1u64; 8], [0u64; 8]);
    let mut k = 1;
    while k < 8 {
        a[k] = a[k - 1].wrapping_mul(MULT);
        g[k] = g[k - 1].wrapping_mul(MULT).wrapping_add(1);
        k += 1;
    }
    (a, g)
};

/// The order of the steps in [`Pcg32::next_f32x7_avx2`]'s two vectors of
/// four states: `shuffle_ps` of (0, 1, 4, 5) and (2, 3, 6, 7) gives 0..8.
#[cfg(target_arch = "x86_64")]
const LANE_STEP: [usize; 8] = [0, 1, 4, 5, 2, 3, 6, 7];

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

    /// The offsets `g_k inc` of [`Pcg32::next_f32x7_avx2`], in its lane
    /// order (they depend on the stream only).
    #[cfg(target_arch = "x86_64")]
    pub(crate) fn steps8_offsets(&self) -> [u64; 8] {
        LANE_STEP.map(|k| JUMP.1[k].wrapping_mul(self.inc))
    }

    /// The next seven [`Pcg32::next_f32`] values (the first seven of the
    /// result; the eighth is the output after them, not drawn): the eight
    /// states `a_k s + g_k inc` at once (64-bit products from
    /// `_mm256_mul_epu32`'s 32-bit halves), then the XSH-RR output and
    /// the conversion lane by lane, the same integers and the same f32
    /// product as the scalar steps. `offsets` is
    /// [`Pcg32::steps8_offsets`] of this generator.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn next_f32x7_avx2(&mut self, offsets: &[u64; 8]) -> [f32; 8] {
        use std::arch::x86_64::*;
        const A: [u64; 8] = {
            let mut a = [0u64; 8];
            let mut k = 0;
            while k < 8 {
                a[k] = JUMP.0[LANE_STEP[k]];
                k += 1;
            }
            a
        };
        const A_HI: [u64; 8] = {
            let mut a = [0u64; 8];
            let mut k = 0;
            while k < 8 {
                a[k] = A[k] >> 32;
                k += 1;
            }
            a
        };
        let s = self.state;
        let sl = _mm256_set1_epi64x(s as i64);
        let sh = _mm256_set1_epi64x((s >> 32) as i64);
        // a s + c mod 2^64: lo·lo + ((hi·a_lo + lo·a_hi) << 32) + c.
        let states = |h: usize| {
            let a = _mm256_loadu_si256(A.as_ptr().add(h) as *const __m256i);
            let a_hi = _mm256_loadu_si256(A_HI.as_ptr().add(h) as *const __m256i);
            let c = _mm256_loadu_si256(offsets.as_ptr().add(h) as *const __m256i);
            let cross = _mm256_add_epi64(_mm256_mul_epu32(sh, a), _mm256_mul_epu32(sl, a_hi));
            let lo = _mm256_add_epi64(_mm256_mul_epu32(sl, a), _mm256_slli_epi64::<32>(cross));
            _mm256_add_epi64(lo, c)
        };
        let (s0, s1) = (states(0), states(4));
        let xs = |old: __m256i| {
            _mm256_srli_epi64::<27>(_mm256_xor_si256(_mm256_srli_epi64::<18>(old), old))
        };
        let pack = |a: __m256i, b: __m256i, hi: bool| {
            let (a, b) = (_mm256_castsi256_ps(a), _mm256_castsi256_ps(b));
            _mm256_castps_si256(if hi {
                _mm256_shuffle_ps::<0xdd>(a, b)
            } else {
                _mm256_shuffle_ps::<0x88>(a, b)
            })
        };
        let x = pack(xs(s0), xs(s1), false);
        let rot = _mm256_srli_epi32::<27>(pack(s0, s1, true));
        // rotate_right: a left shift by 32 gives 0 (rot = 0 keeps x).
        let left = _mm256_sub_epi32(_mm256_set1_epi32(32), rot);
        let r = _mm256_or_si256(_mm256_srlv_epi32(x, rot), _mm256_sllv_epi32(x, left));
        let f = _mm256_mul_ps(
            _mm256_cvtepi32_ps(_mm256_srli_epi32::<8>(r)),
            _mm256_set1_ps(1.0 / 16_777_216.0),
        );
        self.state = JUMP.0[7].wrapping_mul(s).wrapping_add(offsets[7]);
        let mut out = [0.0f32; 8];
        _mm256_storeu_ps(out.as_mut_ptr(), f);
        out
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

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn seven_at_once_match_the_steps() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        for (seq, seed) in [
            (0u64, 0u64),
            (54, 42),
            (u64::MAX, 7),
            (123_456_789, u64::MAX),
        ] {
            let mut a = Pcg32::new(seq, seed);
            let mut b = a.clone();
            let offsets = b.steps8_offsets();
            for round in 0..200 {
                // SAFETY: AVX2 was detected above.
                let u = unsafe { b.next_f32x7_avx2(&offsets) };
                for (k, v) in u.iter().take(7).enumerate() {
                    let e = a.next_f32();
                    assert_eq!(v.to_bits(), e.to_bits(), "{seq} {round} {k}");
                }
                assert_eq!(u[7].to_bits(), a.clone().next_f32().to_bits());
                assert_eq!(a.state, b.state);
            }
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

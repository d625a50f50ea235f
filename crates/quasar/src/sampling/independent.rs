//! The `independent` sampler: uniform random numbers from PCG32.

use super::hash::{hash_words, mix_bits};
use super::pcg32::Pcg32;
use super::Sampler;

/// Independent uniform samples: dimension `d` of sample `i` of pixel `p` is
/// output `d` of the PCG32 stream chosen by hashing (`p`, `seed`), started at
/// a state chosen by hashing (`i`, `seed`). Jumping to `d` costs O(log d).
#[derive(Clone, Debug)]
pub struct IndependentSampler {
    seed: u64,
}

impl IndependentSampler {
    /// An independent sampler with the given seed.
    pub fn new(seed: u64) -> Self {
        IndependentSampler { seed }
    }

    /// The generator at dimension 0 of sample `index` of `pixel`.
    #[inline]
    fn rng_start(&self, pixel: (u32, u32), index: u32) -> Pcg32 {
        let stream = hash_words(&[((pixel.0 as u64) << 32) | pixel.1 as u64, self.seed]);
        let start = mix_bits((index as u64) ^ self.seed.rotate_left(32));
        Pcg32::new(stream, start)
    }

    /// The generator positioned at dimension `dim`.
    #[inline]
    fn rng_at(&self, pixel: (u32, u32), index: u32, dim: u32) -> Pcg32 {
        let mut rng = self.rng_start(pixel, index);
        rng.advance(dim as u64);
        rng
    }
}

impl Sampler for IndependentSampler {
    fn name(&self) -> &str {
        "independent"
    }

    fn get_1d(&self, pixel: (u32, u32), index: u32, dim: u32) -> f32 {
        self.rng_at(pixel, index, dim).next_f32()
    }

    fn get_2d(&self, pixel: (u32, u32), index: u32, dim: u32) -> glam::Vec2 {
        let mut rng = self.rng_at(pixel, index, dim);
        let x = rng.next_f32();
        glam::Vec2::new(x, rng.next_f32())
    }

    fn sequential_rng(&self, pixel: (u32, u32), index: u32) -> Option<Pcg32> {
        Some(self.rng_start(pixel, index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_function_and_consistent_2d() {
        let s = IndependentSampler::new(3);
        assert_eq!(s.get_1d((1, 2), 5, 9), s.get_1d((1, 2), 5, 9));
        let p = s.get_2d((1, 2), 5, 9);
        assert_eq!(p.x, s.get_1d((1, 2), 5, 9));
        assert_eq!(p.y, s.get_1d((1, 2), 5, 10));
        assert_ne!(s.get_1d((1, 2), 5, 9), s.get_1d((1, 2), 6, 9));
        assert_ne!(
            s.get_1d((1, 2), 5, 9),
            IndependentSampler::new(4).get_1d((1, 2), 5, 9)
        );
    }

    #[test]
    fn stream_matches_get_1d_in_any_seek_order() {
        // SampleStream steps the generator; every value must equal the pure
        // function, for consecutive draws, forward and backward seeks and 2D.
        use crate::sampling::SampleStream;
        let s = IndependentSampler::new(11);
        for index in [0u32, 7, 1000] {
            let mut st = SampleStream::new(&s, (5, 9), index);
            let check = |st: &mut SampleStream, two: bool| {
                let d = st.dimension();
                if two {
                    let p = st.next_2d();
                    assert_eq!(p, s.get_2d((5, 9), index, d));
                    assert_eq!(p.y.to_bits(), s.get_1d((5, 9), index, d + 1).to_bits());
                } else {
                    assert_eq!(st.next_1d().to_bits(), s.get_1d((5, 9), index, d).to_bits());
                }
            };
            for step in 0..40u32 {
                match step % 5 {
                    0 => st.seek(st.dimension() + 3),
                    3 => st.seek(step / 2),
                    _ => {}
                }
                check(&mut st, step % 2 == 0);
            }
        }
    }

    #[test]
    fn uniform_mean_and_variance() {
        // Mean 1/2 and variance 1/12 within 5 standard errors (fixed seed).
        let s = IndependentSampler::new(1);
        let n = 100_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let u = s.get_1d((i % 17, i / 17), i, i % 13) as f64;
            sum += u;
            sum2 += u * u;
        }
        let mean = sum / n as f64;
        let var = sum2 / n as f64 - mean * mean;
        let se_mean = (1.0f64 / 12.0 / n as f64).sqrt();
        assert!((mean - 0.5).abs() < 5.0 * se_mean, "{mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "{var}");
    }
}

//! Cameras with Mitsuba 3's conventions: `perspective` and `thinlens`,
//! looking down +z in camera space, image x growing towards camera -x and
//! image y towards camera -y (so `lookat` puts `up` at the top of the image
//! and `left = up × dir` on its left).

use crate::geometry::Ray;
use crate::sampling::warp;
use glam::{Affine3A, Vec2, Vec3};

/// Which image extent `fov` spans (Mitsuba's `fov_axis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// Horizontal.
    X,
    /// Vertical.
    Y,
    /// Diagonal.
    Diagonal,
    /// The smaller of width and height.
    Smaller,
    /// The larger of width and height.
    Larger,
}

impl FovAxis {
    /// Parses Mitsuba's names.
    pub fn parse(s: &str) -> Option<FovAxis> {
        Some(match s {
            "x" => FovAxis::X,
            "y" => FovAxis::Y,
            "diagonal" => FovAxis::Diagonal,
            "smaller" => FovAxis::Smaller,
            "larger" => FovAxis::Larger,
            _ => return None,
        })
    }
}

/// The horizontal field of view (radians) for `fov` degrees along `axis`
/// of an image with aspect ratio `aspect` = width / height (Mitsuba's
/// `parse_fov`).
pub fn horizontal_fov(fov_deg: f32, axis: FovAxis, aspect: f32) -> f32 {
    let fov = fov_deg.to_radians();
    let axis = match axis {
        FovAxis::Smaller if aspect > 1.0 => FovAxis::Y,
        FovAxis::Smaller => FovAxis::X,
        FovAxis::Larger if aspect > 1.0 => FovAxis::X,
        FovAxis::Larger => FovAxis::Y,
        a => a,
    };
    match axis {
        FovAxis::X => fov,
        FovAxis::Y => 2.0 * ((0.5 * fov).tan() * aspect).atan(),
        _ => {
            let diagonal = 2.0 * (0.5 * fov).tan();
            let width = diagonal / (1.0 + 1.0 / (aspect * aspect)).sqrt();
            2.0 * (0.5 * width).atan()
        }
    }
}

/// A pinhole or thin-lens perspective camera.
#[derive(Clone, Debug)]
pub struct Camera {
    /// Camera to world.
    pub to_world: Affine3A,
    /// tan(fov_x / 2).
    pub tan_half_fov_x: f32,
    /// Film width over height.
    pub aspect: f32,
    /// Near clip distance (along the camera's z axis).
    pub near_clip: f32,
    /// Far clip distance.
    pub far_clip: f32,
    /// Lens radius (0: pinhole).
    pub aperture_radius: f32,
    /// Distance of the plane in focus.
    pub focus_distance: f32,
}

impl Camera {
    /// Changes the film aspect ratio, keeping `fov_deg` along `axis` as the
    /// scene file gave it (Mitsuba derives the horizontal field of view from
    /// the film size).
    pub fn set_aspect(&mut self, aspect: f32, fov_deg: f32, axis: FovAxis) {
        self.aspect = aspect;
        self.tan_half_fov_x = (0.5 * horizontal_fov(fov_deg, axis, aspect)).tan();
    }

    /// The ray through the film position `film` in [0, 1]² (x from the
    /// left, y from the top) and the lens sample `lens` in [0, 1)².
    #[inline]
    pub fn generate_ray(&self, film: Vec2, lens: Vec2) -> Ray {
        let near = Vec3::new(
            (1.0 - 2.0 * film.x) * self.tan_half_fov_x,
            (1.0 - 2.0 * film.y) * self.tan_half_fov_x / self.aspect,
            1.0,
        );
        let (o_local, d_local) = if self.aperture_radius > 0.0 {
            let a = warp::square_to_uniform_disk_concentric(lens) * self.aperture_radius;
            let aperture = Vec3::new(a.x, a.y, 0.0);
            let focus = near * self.focus_distance;
            (aperture, (focus - aperture).normalize())
        } else {
            (Vec3::ZERO, near.normalize())
        };
        let inv_z = 1.0 / d_local.z;
        let near_t = self.near_clip * inv_z;
        let far_t = self.far_clip * inv_z;
        let o = self.to_world.transform_point3(o_local);
        let d = self.to_world.transform_vector3(d_local).normalize();
        // Distances along d_local equal distances along d only for rigid
        // transforms; scale them by the transform's stretch of d.
        let stretch = self.to_world.transform_vector3(d_local).length();
        Ray {
            o: o + d * (near_t * stretch),
            d,
            t_max: (far_t - near_t) * stretch,
        }
    }
}

impl Camera {
    /// [`Camera::generate_ray`] for the film positions `film`, appended to
    /// `out`: a pinhole camera's rays eight at a time where the CPU has
    /// AVX (the same IEEE operations lane by lane, so the same rays, bit
    /// for bit), every other ray (a thin lens, the last few) one by one.
    /// A camera ray costs its chain of three square roots and four
    /// divisions, which eight lanes share.
    pub fn generate_rays(&self, film: &[Vec2], lens: &[Vec2], out: &mut Vec<Ray>) {
        debug_assert_eq!(film.len(), lens.len());
        // The rays taken eight at a time.
        #[cfg(target_arch = "x86_64")]
        let done = if self.aperture_radius <= 0.0 && std::arch::is_x86_feature_detected!("avx") {
            for chunk in film.chunks_exact(8) {
                // SAFETY: the CPU has AVX.
                out.extend_from_slice(&unsafe { self.pinhole_rays_avx(chunk.try_into().unwrap()) });
            }
            film.len() / 8 * 8
        } else {
            0
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = 0;
        for (&f, &l) in film[done..].iter().zip(&lens[done..]) {
            out.push(self.generate_ray(f, l));
        }
    }

    /// Eight pinhole rays: `generate_ray`'s operations (glam's `normalize`
    /// is a product by `1 / length`, `Affine3A`'s products sum x, y, z
    /// columns in that order) on eight lanes, without FMA contraction.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn pinhole_rays_avx(&self, film: &[Vec2; 8]) -> [Ray; 8] {
        use std::arch::x86_64::*;
        let splat = |v: f32| _mm256_set1_ps(v);
        let lanes = |f: &dyn Fn(Vec2) -> f32| {
            let v = film.map(f);
            _mm256_loadu_ps(v.as_ptr())
        };
        let (fx, fy) = (lanes(&|f| f.x), lanes(&|f| f.y));
        let (one, two) = (splat(1.0), splat(2.0));
        let tan = splat(self.tan_half_fov_x);
        let nx = _mm256_mul_ps(_mm256_sub_ps(one, _mm256_mul_ps(two, fx)), tan);
        let ny = _mm256_div_ps(
            _mm256_mul_ps(_mm256_sub_ps(one, _mm256_mul_ps(two, fy)), tan),
            splat(self.aspect),
        );
        // near = (nx, ny, 1).normalize().
        let dot = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(nx, nx), _mm256_mul_ps(ny, ny)),
            _mm256_mul_ps(one, one),
        );
        let inv = _mm256_div_ps(one, _mm256_sqrt_ps(dot));
        let (dx, dy, dz) = (
            _mm256_mul_ps(nx, inv),
            _mm256_mul_ps(ny, inv),
            _mm256_mul_ps(one, inv),
        );
        let inv_z = _mm256_div_ps(one, dz);
        let near_t = _mm256_mul_ps(splat(self.near_clip), inv_z);
        let far_t = _mm256_mul_ps(splat(self.far_clip), inv_z);
        let m = &self.to_world.matrix3;
        let v = |c: usize| {
            let (x, y, z) = (m.x_axis[c], m.y_axis[c], m.z_axis[c]);
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(splat(x), dx), _mm256_mul_ps(splat(y), dy)),
                _mm256_mul_ps(splat(z), dz),
            )
        };
        let (vx, vy, vz) = (v(0), v(1), v(2));
        let stretch = _mm256_sqrt_ps(_mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(vx, vx), _mm256_mul_ps(vy, vy)),
            _mm256_mul_ps(vz, vz),
        ));
        let inv_v = _mm256_div_ps(one, stretch);
        let d = [vx, vy, vz].map(|c| _mm256_mul_ps(c, inv_v));
        let o = self.to_world.transform_point3(Vec3::ZERO);
        let off = _mm256_mul_ps(near_t, stretch);
        let t_max = _mm256_mul_ps(_mm256_sub_ps(far_t, near_t), stretch);
        let row = |v: __m256| {
            let mut a = [0.0f32; 8];
            _mm256_storeu_ps(a.as_mut_ptr(), v);
            a
        };
        let o = [0, 1, 2].map(|c| row(_mm256_add_ps(splat(o[c]), _mm256_mul_ps(d[c], off))));
        let (d, t_max) = (d.map(row), row(t_max));
        std::array::from_fn(|j| Ray {
            o: Vec3::new(o[0][j], o[1][j], o[2][j]),
            d: Vec3::new(d[0][j], d[1][j], d[2][j]),
            t_max: t_max[j],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fov_axes() {
        let a = 2.0;
        let fx = horizontal_fov(40.0, FovAxis::X, a);
        assert!((fx - 40f32.to_radians()).abs() < 1e-6);
        let fy = horizontal_fov(40.0, FovAxis::Y, a);
        assert!(((0.5 * fy).tan() - 2.0 * 20f32.to_radians().tan()).abs() < 1e-5);
        assert_eq!(horizontal_fov(40.0, FovAxis::Smaller, a), fy);
        assert_eq!(horizontal_fov(40.0, FovAxis::Larger, a), fx);
        assert_eq!(
            horizontal_fov(40.0, FovAxis::Smaller, 0.5),
            horizontal_fov(40.0, FovAxis::X, 0.5)
        );
    }

    #[test]
    fn image_orientation() {
        let cam = Camera {
            to_world: Affine3A::IDENTITY,
            tan_half_fov_x: 1.0,
            aspect: 1.0,
            near_clip: 0.0,
            far_clip: 100.0,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        };
        // Top-left of the image looks towards camera +x, +y.
        let r = cam.generate_ray(Vec2::new(0.0, 0.0), Vec2::ZERO);
        assert!(r.d.x > 0.0 && r.d.y > 0.0 && r.d.z > 0.0);
        let c = cam.generate_ray(Vec2::new(0.5, 0.5), Vec2::ZERO);
        assert!((c.d - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn thin_lens_rays_meet_on_the_focal_plane() {
        let cam = Camera {
            to_world: Affine3A::from_translation(Vec3::new(1.0, 2.0, 3.0)),
            tan_half_fov_x: 0.5,
            aspect: 1.5,
            near_clip: 0.01,
            far_clip: 100.0,
            aperture_radius: 0.2,
            focus_distance: 4.0,
        };
        let film = Vec2::new(0.3, 0.7);
        let mut points = Vec::new();
        for lens in [
            Vec2::new(0.1, 0.2),
            Vec2::new(0.9, 0.5),
            Vec2::new(0.5, 0.99),
        ] {
            let r = cam.generate_ray(film, lens);
            // Intersect with the plane z = 3 + 4 (camera z = focus distance).
            let t = (7.0 - r.o.z) / r.d.z;
            points.push(r.at(t));
        }
        assert!((points[0] - points[1]).length() < 1e-4 && (points[0] - points[2]).length() < 1e-4);
        let pinhole = Camera {
            aperture_radius: 0.0,
            ..cam.clone()
        };
        let r = pinhole.generate_ray(film, Vec2::ZERO);
        assert!((r.at((7.0 - r.o.z) / r.d.z) - points[0]).length() < 1e-4);
    }

    /// The batched rays are `generate_ray`'s bit for bit: pinhole cameras
    /// with rotated, scaled and sheared frames, near clips and aspects,
    /// batches that are not multiples of eight, and a thin lens (scalar).
    #[test]
    fn batched_rays_are_the_single_rays() {
        use crate::sampling::pcg32::Pcg32;
        use glam::Quat;
        let mut rng = Pcg32::new(7, 3);
        let frames = [
            Affine3A::IDENTITY,
            Affine3A::from_scale_rotation_translation(
                Vec3::new(1.0, 1.0, 1.0),
                Quat::from_euler(glam::EulerRot::YXZ, 2.3, -0.4, 0.1),
                Vec3::new(2.8, 1.3, 3.4),
            ),
            Affine3A::from_scale_rotation_translation(
                Vec3::new(-1.0, 2.5, 0.3),
                Quat::from_euler(glam::EulerRot::XYZ, 0.7, 1.9, -2.2),
                Vec3::new(-278.0, 273.0, -800.0),
            ),
            Affine3A::from_cols_array(&[
                1.0, 0.2, 0.0, 0.3, 1.0, 0.1, 0.0, -0.4, 1.0, 5.0, -6.0, 7.0,
            ]),
        ];
        for (i, &to_world) in frames.iter().enumerate() {
            for (aperture, n) in [(0.0, 61), (0.0, 8), (0.0, 3), (0.05, 19)] {
                let cam = Camera {
                    to_world,
                    tan_half_fov_x: 0.3 + 0.4 * i as f32,
                    aspect: [1.0, 4.0 / 3.0, 0.7, 16.0 / 9.0][i],
                    near_clip: [0.0, 0.01, 1e-3, 2.5][i],
                    far_clip: [1e4, 100.0, 1e30, 50.0][i],
                    aperture_radius: aperture,
                    focus_distance: 3.0,
                };
                let film: Vec<Vec2> = (0..n)
                    .map(|_| Vec2::new(rng.next_f32(), rng.next_f32()))
                    .collect();
                let lens: Vec<Vec2> = (0..n)
                    .map(|_| Vec2::new(rng.next_f32(), rng.next_f32()))
                    .collect();
                let mut rays = Vec::new();
                cam.generate_rays(&film, &lens, &mut rays);
                assert_eq!(rays.len(), n);
                for ((r, &f), &l) in rays.iter().zip(&film).zip(&lens) {
                    let s = cam.generate_ray(f, l);
                    let bits = |r: &Ray| {
                        [r.o.to_array(), r.d.to_array(), [r.t_max; 3]].map(|a| a.map(f32::to_bits))
                    };
                    assert_eq!(
                        bits(r),
                        bits(&s),
                        "frame {i}, film {f}, aperture {aperture}"
                    );
                }
            }
        }
    }
}

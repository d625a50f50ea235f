//! Eight-lane shading of the common vertex for [`super::wavefront`]: a
//! diffuse surface (constant or textured reflectance, one- or two-sided)
//! or smooth plastic with constant reflectances (its Fresnel terms lane by
//! lane, the coating's reflection chosen per lane as `Plastic::sample`
//! chooses it),
//! next-event estimation (towards a mesh emitter sampled by area in the
//! kernel; any other light's sample taken by the scalar code, the kernel
//! doing the rest: delta lights weigh 1, lights at infinity get shadow
//! rays without an end), the power heuristic, cosine-weighted direction
//! sampling, the ray offsets and Russian roulette (AVX through
//! `std::arch`, x86-64 only; elsewhere, or without AVX2 and FMA, every
//! vertex takes the scalar code).
//!
//! Each lane performs the IEEE operations of [`super::path`]'s scalar code
//! in the same order (glam's `dot` is `x x' + y y' + z z'` from the left;
//! no fused multiply-add; `f32::max` and `min`, which return the operand
//! that is not NaN, by selects: `fmax`), so the results are the
//! same bit for bit. What needs a table, a search or a transcendental
//! (the light choice, the point on the light or the whole light sample,
//! a texture lookup) is computed per lane by the scalar functions when the
//! lane is admitted, and so are the shadow rays; the cosine-weighted
//! direction is warped in the kernel (the concentric map's angle is within
//! ±π/4, where `warp::sin_cos_quarter`'s polynomials need no range
//! reduction). A two-sided surface seen from below is shaded with its
//! frame's normal negated, which is `TwoSided`'s flip of both directions
//! bit for bit (each product in the dot products only changes sign).

use super::path::PathIntegrator;
use super::wavefront::Lane;
use super::Counters;
use crate::sampling::SampleStream;
use crate::scene::light::LightContext;
use crate::scene::{Intersection, Scene};

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::Kernel;

/// Without x86-64 there is no kernel: every vertex is scalar.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) struct Kernel {
    pub(crate) admitted: u64,
}

#[cfg(not(target_arch = "x86_64"))]
impl Kernel {
    pub(crate) fn new(_: &PathIntegrator, _: usize, _: &Scene) -> Option<Kernel> {
        None
    }
    pub(crate) fn begin(&mut self) {}
    pub(crate) fn is_full(&self) -> bool {
        false
    }
    pub(crate) fn delta_apart(&self) -> bool {
        false
    }
    pub(crate) fn admit(
        &mut self,
        _: &Scene,
        _: &LightContext,
        _: u32,
        _: &Intersection,
        _: &Lane,
        _: &mut SampleStream,
    ) -> bool {
        false
    }
    pub(crate) fn run(
        &mut self,
        _: &Scene,
        _: &LightContext,
        _: &mut [Lane],
        _: &mut Vec<u32>,
        _: &mut Counters,
    ) {
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::geometry::mesh_solid_angle::may_sample_solid_angle;
    use crate::geometry::ray::{RAY_EPSILON, SHADOW_EPSILON};
    use crate::geometry::sphere_cone8::{ConeLanes, SphereLight};
    use crate::geometry::{Ray, ShapeGeometry};
    use crate::integrator::hemisphere::Hemisphere;
    use crate::integrator::mis::Mis;
    use crate::integrator::path::{env_table_at, max_sheets, PathState};
    use crate::integrator::roulette::RussianRoulette;
    use crate::sampling::dims;
    use crate::scene::bsdf::Diffuse;
    use crate::scene::light::{Light, LightSampler};
    use crate::scene::texture::Texture;
    use glam::Vec3;
    use std::arch::x86_64::*;
    use std::f32::consts::{FRAC_1_PI, FRAC_PI_4};

    type Row = [f32; 8];
    type Row3 = [Row; 3];

    /// The inputs of up to eight admitted lanes, one row per scalar.
    #[derive(Clone, Copy, Default)]
    #[repr(C, align(32))]
    struct Block {
        /// Hit point, geometric normal, shading frame (s, t, n).
        p: Row3,
        ng: Row3,
        fs: Row3,
        ft: Row3,
        fnn: Row3,
        /// Point on the light, its normal.
        lp: Row3,
        ln: Row3,
        /// The light's 1 / area and the probability of choosing it.
        inv_area: Row,
        pmf: Row,
        /// The surface hit and the light chosen (rows of
        /// `Kernel::surfaces` and `Kernel::emission`, gathered by the
        /// kernel).
        surface: [u32; 8],
        light: [u32; 8],
        /// Where the scalar code took the light sample (`SAMPLED`: every
        /// light but a mesh emitter sampled by area), its direction,
        /// radiance and density per solid angle.
        wl: Row3,
        rad: Row3,
        pdf: Row,
        /// The BSDF direction sample (warped to the cosine-weighted
        /// direction in the kernel), the roulette sample.
        u_dir: [Row; 2],
        u_rr: Row,
        /// The lobe sample (plastic: specular or diffuse).
        u_lobe: Row,
        /// The lanes' indices in the batch (their ray and path state are
        /// gathered from the batch's lanes, which keep them until `run`).
        lane: [u32; 8],
        /// Per lane: `SAMPLED`, `LIGHT_OK`, `DELTA`, `INFINITE`, `PLASTIC`
        /// (after the rows, which stay 32-byte aligned).
        flags: [u8; 8],
        /// Per lane: the table of its environment-map samples
        /// (`Scene::env_table`), for the next vertex's MIS weights.
        env_table: [u16; 8],
    }

    /// Lanes admitted before the kernel runs them (`Kernel::is_full`).
    const FLUSH_LANES: usize = 32;

    /// The scalar code took the light sample (in `wl`, `rad`, `pdf`).
    const SAMPLED: u8 = 1;
    /// That sample exists, with radiance and density above zero.
    const LIGHT_OK: u8 = 2;
    /// It is of a delta light.
    const DELTA: u8 = 4;
    /// It lies at infinity (the shadow ray has no end).
    const INFINITE: u8 = 8;
    /// The surface is smooth plastic (its four rows of `Kernel::surfaces`
    /// start at the lane's `surface`).
    const PLASTIC: u8 = 16;

    thread_local! {
        /// Each thread's blocks, kept between renders (a block is 1.2 kB).
        static BLOCKS: std::cell::Cell<Vec<Block>> = const { std::cell::Cell::new(Vec::new()) };
    }

    impl Drop for Kernel {
        fn drop(&mut self) {
            let blocks = std::mem::take(&mut self.blocks);
            // Where the thread is exiting, the blocks are dropped instead.
            let _ = BLOCKS.try_with(|b| b.set(blocks));
        }
    }

    /// What the kernel gives back for a block.
    #[derive(Clone, Copy, Default)]
    #[repr(C, align(32))]
    struct Out {
        /// Shadow ray origin and direction (`t_max = 1 − SHADOW_EPSILON`,
        /// or ∞ for the lanes of `Block::infinite`).
        so: Row3,
        sd: Row3,
        /// The light sample's contribution, where unoccluded.
        contrib: Row3,
        /// The next ray and throughput, and the sampled direction's pdf.
        o: Row3,
        d: Row3,
        beta: Row3,
        pdf: Row,
        /// Bit k: lane k casts a shadow ray (to infinity); lane k's path
        /// goes on; its direction was a delta lobe's (plastic's coating).
        shadow: u32,
        infinite: u32,
        alive: u32,
        delta: u32,
    }

    /// What the kernel knows of a shape's BSDF.
    #[derive(Clone, Copy, PartialEq, Eq)]
    enum Surface {
        /// Not diffuse: the scalar code shades it.
        Other,
        /// Diffuse (`back`: on both sides, `TwoSided` of two diffuse BSDFs,
        /// the back side's; where the direction of arrival is not above the
        /// shading frame, the frame is flipped, which is `TwoSided`'s
        /// `flip` of both directions exactly: each product of the dot
        /// products changes sign, nothing is rounded differently).
        ///
        /// With `flags` `PLASTIC` (and `front` a row, no `back`): smooth
        /// plastic with constant reflectances (`Plastic`), four rows of
        /// `Kernel::surfaces` from `front`'s, `[ρ, q]`, `[ρ / (1 − ρ_int),
        /// η]`, `[specular, 1 / η]`, `[η², specular sampling weight, 0, 0]`.
        Diffuse {
            front: Side,
            back: Option<Side>,
            flags: u8,
        },
    }

    /// Where a side's reflectance and survival probability come from.
    #[derive(Clone, Copy, PartialEq, Eq)]
    enum Side {
        /// A row of `Kernel::surfaces` (constant).
        Row(u32),
        /// `Kernel::textured[k]`: the side's BSDF and the front's (whose
        /// albedo the roulette reads), evaluated at the hit.
        Texture(u32),
    }

    /// The eight-wide kernel: its settings and the lanes admitted this step.
    pub(crate) struct Kernel {
        rr: RussianRoulette,
        rr_depth: u32,
        light_sampler: LightSampler,
        /// Environment maps sample from their tables by the receiver's
        /// plane or normal (`PathIntegrator::uses_env_tables`).
        env_tables: bool,
        /// Shadow rays cross thin dielectric sheets
        /// (`PathIntegrator::sheet_shadows`), as many as a path could
        /// before `max_depth` (`u32::MAX`: unlimited).
        sheet_shadows: bool,
        max_depth: u32,
        /// Delta lights are sampled apart (by the scalar code, when the
        /// vertex is admitted: `Tracer::delta_lights_at`); the light
        /// sample is then chosen among the others.
        pub(crate) delta_apart: bool,
        radiance_threshold: f32,
        blocks: Vec<Block>,
        /// Per light: its shape where it is an area light on a mesh (what
        /// the kernel samples).
        area_lights: Vec<Option<u32>>,
        /// Per shape: (reflectance, survival probability by reflectance)
        /// where its BSDF is diffuse with a constant reflectance; then the
        /// back sides of two-sided ones; then a row for each textured hit
        /// admitted this step.
        surfaces: Vec<[f32; 4]>,
        /// Rows of `surfaces` kept from step to step (the shapes', then
        /// the back sides' of two-sided surfaces).
        fixed_rows: usize,
        /// Per shape: its BSDF is diffuse (`surfaces` holds its
        /// reflectance, or its texture is evaluated at the hit) or not.
        diffuse: Vec<Surface>,
        /// The BSDFs of `Side::Texture`: (the side's, the front's).
        textured: Vec<(Diffuse, Diffuse)>,
        /// Per light: the radiance of `area_lights` (zero elsewhere), and
        /// a last row of zeros for the lanes without a light.
        emission: Vec<[f32; 4]>,
        /// Vertices shaded so far.
        pub(crate) admitted: u64,
        /// Some surface is plastic (`shade` leaves its code out otherwise).
        plastic: bool,
        /// Lanes admitted this step (eight a block).
        count: usize,
        /// Per light: it is an environment map (whose samples are taken
        /// in batches, `Deferred`).
        envmap: Vec<bool>,
        /// Per light: the sphere of an area light on a sphere (whose
        /// samples are taken eight at a time, `sphere_cone8`).
        sphere: Vec<Option<SphereLight>>,
        /// The admitted lanes whose light sample is still to be taken (at
        /// the start of `run`), and the environment maps' cells.
        deferred: Vec<Deferred>,
        cells: Vec<crate::scene::light::EnvCell>,
    }

    /// An admitted lane's light sample by the scalar code (every light but
    /// a mesh emitter sampled by area), taken in `run` with the others of
    /// the batch: an environment map's tables are megabytes, and a sample
    /// reads a guide entry and then its cell's texels, two cache misses
    /// that a loop over one sample at a time cannot overlap; the other
    /// lights' samples are chains of square roots and divisions, which
    /// overlap from lane to lane in a loop of their own (a sphere light's
    /// eight at a time in AVX lanes, `geometry::sphere_cone8`).
    #[derive(Clone, Copy)]
    struct Deferred {
        /// The lane's place among the admitted (block k / 8, lane k % 8).
        k: u32,
        light: u32,
        /// The table of an environment map's sample.
        env_table: u16,
        u: glam::Vec2,
        p: Vec3,
    }

    impl Kernel {
        /// The kernel where the CPU has it and the settings are those it
        /// implements (NEE on, power heuristic, cosine hemisphere).
        pub(crate) fn new(it: &PathIntegrator, n: usize, scene: &Scene) -> Option<Kernel> {
            // One light sample a vertex: not where every light is sampled.
            let settings = it.nee
                && it.mis == Mis::Power
                && it.hemisphere == Hemisphere::Cosine
                && !it.every_light(scene);
            if !(settings && crate::geometry::simd8::available()) {
                return None;
            }
            // Per light: its shape and radiance where it is an area light on
            // a mesh; the emission table ends with a row of zeros.
            let mesh_area = |l: &dyn Light| {
                let a = l.as_area()?;
                let shape = &scene.shapes[a.shape as usize];
                matches!(shape.geometry, ShapeGeometry::Mesh(_)).then_some((a.shape, a.radiance))
            };
            let (area_lights, mut emission): (Vec<Option<u32>>, Vec<[f32; 4]>) = scene
                .lights
                .iter()
                .map(|l| {
                    let m = mesh_area(l.as_ref());
                    let e = m.map_or(Vec3::ZERO, |(_, e)| e);
                    (m.map(|(shape, _)| shape), [e.x, e.y, e.z, 0.0])
                })
                .unzip();
            emission.push([0.0; 4]);
            // One row per shape first (zero where unused), then the rows
            // of the back sides of two-sided surfaces.
            let n_shapes = scene.shapes.len();
            let mut surfaces = vec![[0.0; 4]; n_shapes];
            let (mut diffuse, mut textured) = (Vec::new(), Vec::new());
            let mut plastics: Vec<[[f32; 4]; 4]> = Vec::new();
            let mut side = |d: &Diffuse, front: &Diffuse, row: Option<usize>| match (
                &d.reflectance,
                &front.reflectance,
            ) {
                (Texture::Constant(rho), Texture::Constant(f)) => {
                    let r = [rho.x, rho.y, rho.z, survival(it.rr, *f)];
                    let row = row.unwrap_or_else(|| {
                        surfaces.push([0.0; 4]);
                        surfaces.len() - 1
                    });
                    surfaces[row] = r;
                    Side::Row(row as u32)
                }
                _ => {
                    textured.push((d.clone(), front.clone()));
                    Side::Texture((textured.len() - 1) as u32)
                }
            };
            for s in 0..n_shapes {
                let two_sided = || {
                    let b = scene.bsdfs.get(scene.shapes[s].bsdf as usize)?;
                    let t = b.as_two_sided()?;
                    Some((t.front.as_diffuse()?, t.back.as_diffuse()?))
                };
                let kind = if let Some(d) = scene.diffuse_bsdf(s as u32) {
                    Surface::Diffuse {
                        front: side(d, d, Some(s)),
                        back: None,
                        flags: 0,
                    }
                } else if let Some((front, back)) = two_sided() {
                    Surface::Diffuse {
                        front: side(front, front, Some(s)),
                        back: Some(side(back, front, None)),
                        flags: 0,
                    }
                } else if let Some(c) = scene
                    .bsdfs
                    .get(scene.shapes[s].bsdf as usize)
                    .and_then(|b| b.as_plastic()?.kernel_constants())
                {
                    // Rows appended below (numbered among the plastics here).
                    let (rho, k, sp) = (c.rho, c.k, c.specular);
                    plastics.push([
                        [rho.x, rho.y, rho.z, survival(it.rr, rho)],
                        [k.x, k.y, k.z, c.eta],
                        [sp.x, sp.y, sp.z, c.inv_eta],
                        [c.eta2, c.specular_sampling_weight, 0.0, 0.0],
                    ]);
                    Surface::Diffuse {
                        front: Side::Row((plastics.len() - 1) as u32),
                        back: None,
                        flags: PLASTIC,
                    }
                } else {
                    Surface::Other
                };
                diffuse.push(kind);
            }
            let base = surfaces.len() as u32;
            surfaces.extend(plastics.iter().flatten());
            for kind in &mut diffuse {
                if let Surface::Diffuse {
                    front: Side::Row(k),
                    flags: PLASTIC,
                    ..
                } = kind
                {
                    *k = base + 4 * *k;
                }
            }
            let plastic = !plastics.is_empty();
            // Without a diffuse or plastic surface no vertex would be admitted, and
            // the batch alone costs instructions (veach-mis: +2.5 %).
            if !diffuse.iter().any(|&k| k != Surface::Other) {
                return None;
            }
            let mut blocks = BLOCKS.with(|b| b.take());
            blocks.resize(n.div_ceil(8), Block::default());
            Some(Kernel {
                fixed_rows: surfaces.len(),
                surfaces,
                diffuse,
                textured,
                emission,
                area_lights,
                rr: it.rr,
                rr_depth: it.rr_depth,
                light_sampler: it.light_sampler,
                env_tables: it.uses_env_tables(),
                sheet_shadows: it.sheet_shadows,
                max_depth: u32::try_from(it.max_depth).unwrap_or(u32::MAX),
                delta_apart: it.delta_lights_apart(scene),
                radiance_threshold: it.radiance_threshold,
                blocks,
                admitted: 0,
                plastic,
                count: 0,
                envmap: scene
                    .lights
                    .iter()
                    .map(|l| l.as_envmap().is_some())
                    .collect(),
                sphere: scene
                    .lights
                    .iter()
                    .map(|l| {
                        let area = l.as_area()?;
                        let shape = &scene.shapes[area.shape as usize];
                        match &shape.geometry {
                            ShapeGeometry::Sphere(s) => Some(SphereLight::new(
                                s.center,
                                s.radius,
                                shape.flip_normals,
                                area.radiance,
                            )),
                            _ => None,
                        }
                    })
                    .collect(),
                deferred: Vec::new(),
                cells: Vec::new(),
            })
        }

        /// Starts a step: no lane admitted.
        pub(crate) fn begin(&mut self) {
            self.count = 0;
            self.surfaces.truncate(self.fixed_rows);
        }

        /// Whether the admitted lanes fill `FLUSH_LANES`: the caller then
        /// runs them and begins anew, so that the blocks the kernel reads
        /// are the few just written, still in the L1 cache (a tile's 32
        /// blocks, 1.2 kB each, would not fit it). Each lane's operations
        /// and their order are the same however the lanes are grouped.
        #[inline(always)]
        pub(crate) fn is_full(&self) -> bool {
            self.count == FLUSH_LANES
        }

        /// Whether the delta lights are sampled apart: the caller adds
        /// their samples for each vertex the kernel admits.
        #[inline(always)]
        pub(crate) fn delta_apart(&self) -> bool {
            self.delta_apart
        }

        /// Takes lane `i` (at the hit `its`) into the kernel if its vertex
        /// is the common case, drawing the bounce's samples from `stream`;
        /// false leaves it to the scalar code, which draws them (again,
        /// where they were drawn to choose the light: the same values, a
        /// sample being a pure function of its dimension).
        #[inline(always)]
        pub(crate) fn admit(
            &mut self,
            scene: &Scene,
            lights: &LightContext,
            i: u32,
            its: &Intersection,
            lane: &Lane,
            stream: &mut SampleStream,
        ) -> bool {
            let hit = &its.hit;
            let Surface::Diffuse {
                front,
                back,
                flags: plastic,
            } = self.diffuse[its.shape as usize]
            else {
                return false;
            };
            // `TwoSided`: the back side where `wi.z > 0` fails (the same
            // dot product as `Frame::to_local`'s).
            let (side, flip) = match back {
                Some(back) if !((-lane.ray.d).dot(hit.shading.n) > 0.0) => (back, true),
                _ => (front, false),
            };
            let u = stream.next_bounce(dims::bounce(lane.st.depth));
            let k = self.count;
            let b = &mut self.blocks[k / 8];
            let j = k % 8;
            let set = |r: &mut Row3, v: Vec3| {
                r[0][j] = v.x;
                r[1][j] = v.y;
                r[2][j] = v.z;
            };
            b.surface[j] = match side {
                Side::Row(row) => row,
                Side::Texture(k) => {
                    let (d, front) = &self.textured[k as usize];
                    self.surfaces.push(textured(d, front, self.rr, hit.uv));
                    (self.surfaces.len() - 1) as u32
                }
            };
            // The light sample: a mesh emitter sampled by area in the
            // kernel, any other by the scalar code (`scatter_with`'s).
            let dist = if self.delta_apart {
                scene.light_selection_without_delta(self.light_sampler)
            } else {
                scene.light_selection(self.light_sampler)
            };
            let chosen = dist.sample(u.light_choice);
            let env_table = env_table_at(self.env_tables, scene, lights, its, -lane.ray.d);
            b.env_table[j] = env_table;
            let mesh = chosen.and_then(|(li, pmf)| {
                let shape = &lights.shapes[self.area_lights[li]? as usize];
                let ShapeGeometry::Mesh(m) = &shape.geometry else {
                    return None;
                };
                (!may_sample_solid_angle(m, hit.p)).then_some((li, pmf, shape))
            });
            if let Some((li, pmf, shape)) = mesh {
                let (lp, ln) = shape.sample_area(u.light_point);
                set(&mut b.lp, lp);
                set(&mut b.ln, ln);
                b.inv_area[j] = shape.inv_area();
                b.pmf[j] = pmf;
                b.light[j] = li as u32;
                b.flags[j] = plastic;
            } else if let Some((li, pmf)) = chosen {
                // Taken at the start of `run`, with the batch's others.
                self.deferred.push(Deferred {
                    k: k as u32,
                    light: li as u32,
                    env_table,
                    u: u.light_point,
                    p: hit.p,
                });
                b.pmf[j] = pmf;
                b.flags[j] = SAMPLED | plastic;
            } else {
                // No light (the scene has none): the zero row.
                set_light_sample(b, j, None, plastic, (self.emission.len() - 1) as u32);
            }
            set(&mut b.p, hit.p);
            set(&mut b.ng, hit.n);
            set(&mut b.fs, hit.shading.s);
            set(&mut b.ft, hit.shading.t);
            set(
                &mut b.fnn,
                if flip { -hit.shading.n } else { hit.shading.n },
            );
            b.u_dir[0][j] = u.bsdf_direction.x;
            b.u_dir[1][j] = u.bsdf_direction.y;
            b.u_rr[j] = u.russian_roulette;
            b.u_lobe[j] = u.bsdf_lobe;
            self.admitted += 1;
            b.lane[j] = i;
            self.count += 1;
            true
        }

        /// Shades the lanes admitted this step: their light samples (and
        /// shadow rays), next rays and roulette; lanes whose paths go on
        /// are pushed to `next`.
        pub(crate) fn run(
            &mut self,
            scene: &Scene,
            lights: &LightContext,
            lanes: &mut [Lane],
            next: &mut Vec<u32>,
            counters: &mut Counters,
        ) {
            if !self.deferred.is_empty() {
                self.take_deferred(scene, lights);
            }
            let n = self.count;
            counters.vertices += n as u64;
            counters.kernel_vertices += n as u64;
            let mut out = Out::default();
            if !n.is_multiple_of(8) {
                // The last block's unused lanes gather lane 0 (an index
                // left from an earlier, larger batch could be past the end).
                // So could a light index (the blocks outlive a scene).
                let last = &mut self.blocks[n / 8];
                last.lane[n % 8..].fill(0);
                last.light[n % 8..].fill(0);
                last.surface[n % 8..].fill(0);
                last.flags[n % 8..].fill(0);
            }
            let settings = (self.radiance_threshold, self.rr, self.rr_depth);
            let tables = (self.surfaces.as_ptr(), self.emission.as_ptr());
            for (bi, block) in self.blocks.iter().enumerate().take(n.div_ceil(8)) {
                // SAFETY: the kernel exists only where AVX2 and FMA were
                // detected (`Kernel::new`); the block's lane indices are
                // below `lanes.len()`.
                unsafe {
                    if self.plastic {
                        shade::<true>(block, lanes.as_ptr(), tables, settings, &mut out)
                    } else {
                        shade::<false>(block, lanes.as_ptr(), tables, settings, &mut out)
                    }
                };
                for j in 0..(n - bi * 8).min(8) {
                    let i = block.lane[j] as usize;
                    let lane = &mut lanes[i];
                    let get = |r: &Row3| Vec3::new(r[0][j], r[1][j], r[2][j]);
                    if out.shadow >> j & 1 != 0 {
                        let shadow = Ray {
                            o: get(&out.so),
                            d: get(&out.sd),
                            t_max: if out.infinite >> j & 1 != 0 {
                                f32::INFINITY
                            } else {
                                1.0 - SHADOW_EPSILON
                            },
                        };
                        counters.rays += 1;
                        let sheets = max_sheets(self.sheet_shadows, self.max_depth, lane.st.depth);
                        let tr = scene.transmittance(&shadow, sheets);
                        if tr != Vec3::ZERO {
                            lane.l += get(&out.contrib) * tr;
                        }
                    }
                    if out.alive >> j & 1 != 0 {
                        // The lane still holds the state it arrived with.
                        let st = lane.st;
                        lane.ray = Ray::new(get(&out.o), get(&out.d));
                        lane.st = PathState {
                            beta: get(&out.beta),
                            split: st.split,
                            eta: st.eta * 1.0,
                            depth: st.depth + 1,
                            index: st.index,
                            prev_delta: out.delta >> j & 1 != 0,
                            prev_pdf: out.pdf[j],
                            prev_p: get(&block.p),
                            prev_table: block.env_table[j],
                        };
                        next.push(i as u32);
                    }
                }
            }
        }
    }

    impl Kernel {
        /// The deferred light samples: the same operations as
        /// `light_sample`'s for each lane, an environment map's in three
        /// passes over the batch so that their cache misses overlap
        /// (prefetch each guide entry, find each cell and prefetch its
        /// texels, then finish each sample).
        #[inline(never)]
        fn take_deferred(&mut self, scene: &Scene, lights: &LightContext) {
            // The deferred lane's light as an environment map (the table
            // spares the other lights the virtual call).
            let envmap = &self.envmap;
            let env = |d: &Deferred| {
                let li = d.light as usize;
                envmap[li]
                    .then(|| scene.lights[li].as_envmap())
                    .flatten()
                    .map(|e| e.for_context(lights).table(d.env_table))
            };
            for d in &self.deferred {
                if let Some(e) = env(d) {
                    e.prefetch_sample(d.u);
                }
            }
            if self.env_tables {
                for d in &self.deferred {
                    if let Some(e) = env(d) {
                        e.prefetch_block(d.u);
                    }
                }
            }
            self.cells.clear();
            for d in &self.deferred {
                if let Some(e) = env(d) {
                    self.cells.push(e.sample_cell(d.u));
                }
            }
            let zero_row = (self.emission.len() - 1) as u32;
            let mut cells = self.cells.iter();
            // Sphere lights' samples eight at a time.
            let mut cone = (ConeLanes::default(), [0u32; 8], 0usize);
            for (di, d) in self.deferred.iter().enumerate() {
                let li = d.light as usize;
                if let Some(sl) = &self.sphere[li] {
                    cone.0.set(cone.2, sl, d.p, d.u);
                    cone.1[cone.2] = di as u32;
                    cone.2 += 1;
                    if cone.2 == 8 {
                        let spheres = (&self.sphere[..], &self.deferred[..]);
                        sphere_samples(&mut self.blocks, spheres, &cone, scene, lights, zero_row);
                        cone.2 = 0;
                    }
                    continue;
                }
                let ls = match env(d) {
                    Some(e) => {
                        usable(e.sample_li_cell(lights, d.p, *cells.next().expect("a cell")))
                    }
                    None => light_sample(scene, lights, li, d.p, d.u),
                };
                set_deferred_sample(&mut self.blocks, d, ls, zero_row);
            }
            if cone.2 > 0 {
                let spheres = (&self.sphere[..], &self.deferred[..]);
                sphere_samples(&mut self.blocks, spheres, &cone, scene, lights, zero_row);
            }
            self.deferred.clear();
        }
    }

    /// The first `n` of the sphere-light samples `lanes` (of the deferred
    /// samples `at`), eight at once, into their rows; a lane whose point
    /// is inside its sphere is sampled by the scalar code (by area).
    #[inline(never)]
    fn sphere_samples(
        blocks: &mut [Block],
        (sphere, deferred): (&[Option<SphereLight>], &[Deferred]),
        (lanes, at, n): &(ConeLanes, [u32; 8], usize),
        scene: &Scene,
        lights: &LightContext,
        zero_row: u32,
    ) {
        // SAFETY: the kernel exists only where the CPU has AVX2.
        let out = unsafe { lanes.sample() };
        for (k, &di) in at[..*n].iter().enumerate() {
            let d = &deferred[di as usize];
            let li = d.light as usize;
            let ls = if out.inside & 1 << k != 0 {
                light_sample(scene, lights, li, d.p, d.u)
            } else if out.usable & 1 << k != 0 {
                let v = |a: &[[f32; 8]; 3]| Vec3::new(a[0][k], a[1][k], a[2][k]);
                Some(crate::scene::light::LightSample {
                    wi: v(&out.wi),
                    p: v(&out.p),
                    n: v(&out.n),
                    radiance: sphere[li].as_ref().expect("a sphere light").radiance(),
                    pdf: out.pdf[k],
                    delta: false,
                    infinite: false,
                })
            } else {
                None
            };
            set_deferred_sample(blocks, d, ls, zero_row);
        }
    }

    /// [`set_light_sample`] of the deferred sample `d`, into its lane's row
    /// (whose plastic flag `admit` set).
    #[inline(always)]
    fn set_deferred_sample(
        blocks: &mut [Block],
        d: &Deferred,
        ls: Option<crate::scene::light::LightSample>,
        zero_row: u32,
    ) {
        let (k, j) = (d.k as usize / 8, d.k as usize % 8);
        let b = &mut blocks[k];
        let plastic = b.flags[j] & PLASTIC;
        set_light_sample(b, j, ls.map(|ls| (d.light as usize, ls)), plastic, zero_row);
    }

    /// Lane `j`'s light sample of light `li` as the scalar code took it
    /// (or none: the emission table's last row, `zero_row`, which is zero),
    /// with the surface's `plastic` flag.
    #[inline(always)]
    fn set_light_sample(
        b: &mut Block,
        j: usize,
        ls: Option<(usize, crate::scene::light::LightSample)>,
        plastic: u8,
        zero_row: u32,
    ) {
        let set = |r: &mut Row3, v: Vec3| {
            r[0][j] = v.x;
            r[1][j] = v.y;
            r[2][j] = v.z;
        };
        if let Some((li, ls)) = ls {
            set(&mut b.lp, ls.p);
            set(&mut b.ln, ls.n);
            set(&mut b.wl, ls.wi);
            set(&mut b.rad, ls.radiance);
            b.pdf[j] = ls.pdf;
            b.light[j] = li as u32;
            let flag = |on: bool, f: u8| if on { f } else { 0 };
            b.flags[j] =
                SAMPLED | LIGHT_OK | flag(ls.delta, DELTA) | flag(ls.infinite, INFINITE) | plastic;
        } else {
            b.light[j] = zero_row;
            b.flags[j] = SAMPLED | plastic;
        }
    }

    /// The reflectance of a textured diffuse side `d` at `uv`, and the
    /// survival probability by the front side's (out of line: the common
    /// surface has a constant reflectance).
    #[inline(never)]
    fn textured(d: &Diffuse, front: &Diffuse, rr: RussianRoulette, uv: glam::Vec2) -> [f32; 4] {
        let rho = d.reflectance.eval(uv);
        let q = match rr {
            RussianRoulette::Reflectance => survival(rr, front.reflectance.eval(uv)),
            _ => 0.0,
        };
        [rho.x, rho.y, rho.z, q]
    }

    /// `scatter_with`'s light sample of light `li` at `p` (None where it
    /// has no radiance or density), for the lights the kernel does not
    /// sample itself; out of line, as it is rarer.
    #[inline(never)]
    fn light_sample(
        scene: &Scene,
        lights: &LightContext,
        li: usize,
        p: Vec3,
        u: glam::Vec2,
    ) -> Option<crate::scene::light::LightSample> {
        let light = &scene.lights[li];
        usable(match light.as_area() {
            Some(area) => area.sample_li(lights, p, u),
            None => light.sample_li(lights, p, u),
        })
    }

    /// A light sample the scalar code keeps: with radiance and density.
    #[inline(always)]
    fn usable(
        ls: Option<crate::scene::light::LightSample>,
    ) -> Option<crate::scene::light::LightSample> {
        ls.filter(|ls| ls.radiance != Vec3::ZERO && ls.pdf > 0.0)
    }

    /// The survival probability by reflectance (unused by the other rules).
    fn survival(rr: RussianRoulette, rho: Vec3) -> f32 {
        if rr == RussianRoulette::Reflectance {
            rr.survival(Vec3::ZERO, 1.0, rho)
        } else {
            0.0
        }
    }

    #[derive(Clone, Copy)]
    struct V(__m256);
    #[derive(Clone, Copy)]
    struct M(__m256);

    #[inline(always)]
    unsafe fn ld(r: &Row) -> V {
        V(_mm256_load_ps(r.as_ptr()))
    }
    #[inline(always)]
    unsafe fn ld3(r: &Row3) -> [V; 3] {
        [ld(&r[0]), ld(&r[1]), ld(&r[2])]
    }
    #[inline(always)]
    unsafe fn st(v: V, r: &mut Row) {
        _mm256_store_ps(r.as_mut_ptr(), v.0)
    }
    #[inline(always)]
    unsafe fn st3(v: [V; 3], r: &mut Row3) {
        st(v[0], &mut r[0]);
        st(v[1], &mut r[1]);
        st(v[2], &mut r[2]);
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> V {
        V(_mm256_set1_ps(x))
    }
    #[inline(always)]
    unsafe fn add(a: V, b: V) -> V {
        V(_mm256_add_ps(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn sub(a: V, b: V) -> V {
        V(_mm256_sub_ps(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn mul(a: V, b: V) -> V {
        V(_mm256_mul_ps(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn div(a: V, b: V) -> V {
        V(_mm256_div_ps(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn sqrt(a: V) -> V {
        V(_mm256_sqrt_ps(a.0))
    }
    #[inline(always)]
    unsafe fn abs(a: V) -> V {
        V(_mm256_andnot_ps(_mm256_set1_ps(-0.0), a.0))
    }
    #[inline(always)]
    unsafe fn neg(a: V) -> V {
        V(_mm256_xor_ps(_mm256_set1_ps(-0.0), a.0))
    }
    #[inline(always)]
    unsafe fn lt(a: V, b: V) -> M {
        M(_mm256_cmp_ps::<_CMP_LT_OQ>(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn le(a: V, b: V) -> M {
        M(_mm256_cmp_ps::<_CMP_LE_OQ>(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn gt(a: V, b: V) -> M {
        M(_mm256_cmp_ps::<_CMP_GT_OQ>(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn ge(a: V, b: V) -> M {
        M(_mm256_cmp_ps::<_CMP_GE_OQ>(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn eq(a: V, b: V) -> M {
        M(_mm256_cmp_ps::<_CMP_EQ_OQ>(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn and(a: M, b: M) -> M {
        M(_mm256_and_ps(a.0, b.0))
    }
    #[inline(always)]
    unsafe fn or(a: M, b: M) -> M {
        M(_mm256_or_ps(a.0, b.0))
    }
    /// `a & !b`.
    #[inline(always)]
    unsafe fn and_not(a: M, b: M) -> M {
        M(_mm256_andnot_ps(b.0, a.0))
    }
    #[inline(always)]
    unsafe fn bits(m: M) -> u32 {
        _mm256_movemask_ps(m.0) as u32
    }
    /// `if m { a } else { b }` per lane, of masks.
    #[inline(always)]
    unsafe fn sel_m(m: M, a: M, b: M) -> M {
        M(_mm256_blendv_ps(b.0, a.0, m.0))
    }
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    unsafe fn sel(m: M, a: V, b: V) -> V {
        V(_mm256_blendv_ps(b.0, a.0, m.0))
    }
    #[inline(always)]
    unsafe fn sel3(m: M, a: [V; 3], b: [V; 3]) -> [V; 3] {
        [sel(m, a[0], b[0]), sel(m, a[1], b[1]), sel(m, a[2], b[2])]
    }
    /// `f32::max(a, b)`: the operand that is not NaN where one is.
    #[inline(always)]
    unsafe fn fmax(a: V, b: V) -> V {
        // maxps returns its second operand where either is NaN.
        let m = V(_mm256_max_ps(b.0, a.0));
        sel(M(_mm256_cmp_ps::<_CMP_UNORD_Q>(a.0, a.0)), b, m)
    }
    /// `f32::min(a, c)` for a constant `c` that is not NaN.
    #[inline(always)]
    unsafe fn fmin_c(a: V, c: f32) -> V {
        V(_mm256_min_ps(a.0, _mm256_set1_ps(c)))
    }
    /// `f32::max(a, c)` for a constant `c` that is not NaN.
    #[inline(always)]
    unsafe fn fmax_c(a: V, c: f32) -> V {
        V(_mm256_max_ps(a.0, _mm256_set1_ps(c)))
    }
    /// glam's `Vec3::dot`.
    #[inline(always)]
    unsafe fn dot(a: [V; 3], b: [V; 3]) -> V {
        add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))
    }
    #[inline(always)]
    unsafe fn sub3(a: [V; 3], b: [V; 3]) -> [V; 3] {
        [sub(a[0], b[0]), sub(a[1], b[1]), sub(a[2], b[2])]
    }
    #[inline(always)]
    unsafe fn add3(a: [V; 3], b: [V; 3]) -> [V; 3] {
        [add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2])]
    }
    #[inline(always)]
    unsafe fn mul3(a: [V; 3], b: [V; 3]) -> [V; 3] {
        [mul(a[0], b[0]), mul(a[1], b[1]), mul(a[2], b[2])]
    }
    #[inline(always)]
    unsafe fn scale3(a: [V; 3], s: V) -> [V; 3] {
        [mul(a[0], s), mul(a[1], s), mul(a[2], s)]
    }
    #[inline(always)]
    unsafe fn div3(a: [V; 3], s: V) -> [V; 3] {
        [div(a[0], s), div(a[1], s), div(a[2], s)]
    }
    /// glam's `max_element`: `x.max(y.max(z))`.
    #[inline(always)]
    unsafe fn max_element(a: [V; 3]) -> V {
        fmax(a[0], fmax(a[1], a[2]))
    }
    /// `v == Vec3::ZERO`.
    #[inline(always)]
    unsafe fn is_zero3(a: [V; 3]) -> M {
        let z = splat(0.0);
        and(and(eq(a[0], z), eq(a[1], z)), eq(a[2], z))
    }
    /// `Frame::to_local`.
    #[inline(always)]
    unsafe fn to_local(f: &[[V; 3]; 3], v: [V; 3]) -> [V; 3] {
        [dot(v, f[0]), dot(v, f[1]), dot(v, f[2])]
    }
    /// `geometry::ray::offset_origin`, lane by lane: `p ± n m` (the scalar
    /// code's `p + n (−m)` is the same IEEE result) with `m` from the
    /// largest |p| component, which its comparisons and `f32::max` give
    /// alike where no component is NaN.
    #[inline(always)]
    unsafe fn offset_origin(p: [V; 3], n: [V; 3], d: [V; 3]) -> [V; 3] {
        let a = [abs(p[0]), abs(p[1]), abs(p[2])];
        let mag = mul(add(splat(1.0), max_element(a)), splat(RAY_EPSILON));
        let offset = scale3(n, mag);
        let front = ge(dot(d, n), splat(0.0));
        sel3(front, add3(p, offset), sub3(p, offset))
    }

    /// A block's plastic lanes: their constants (the rows of a plastic's
    /// `Surface::Diffuse`) and F(θi) and P(specular) at wi.
    struct Plastic8 {
        k: [V; 3],
        specular: [V; 3],
        eta: V,
        inv_eta: V,
        eta2: V,
        f_i: V,
        p_spec: V,
    }

    impl Plastic8 {
        /// The scalar factor of `Plastic`'s diffuse term,
        /// `(1 − F(θi)) (1 − F(θo)) / η²`.
        #[inline(always)]
        unsafe fn diffuse_factor(&self, f_o: V) -> V {
            let one = splat(1.0);
            div(mul(sub(one, self.f_i), sub(one, f_o)), self.eta2)
        }
    }

    /// `fresnel_dielectric(cos_i, eta).0` for `cos_i ≥ 0` (from outside),
    /// lane by lane (`inv_eta` is its `1 / eta`).
    #[inline(always)]
    unsafe fn fresnel_outside(cos_i: V, eta: V, inv_eta: V) -> V {
        let (zero, one) = (splat(0.0), splat(1.0));
        let cos_t2 = sub(one, mul(mul(inv_eta, inv_eta), sub(one, mul(cos_i, cos_i))));
        let ci = abs(cos_i);
        let ct = sqrt(fmax_c(cos_t2, 0.0));
        let a_s = div(sub(ci, mul(eta, ct)), add(ci, mul(eta, ct)));
        let a_p = div(sub(ct, mul(eta, ci)), add(ct, mul(eta, ci)));
        let r = mul(splat(0.5), add(mul(a_s, a_s), mul(a_p, a_p)));
        let r = sel(eq(eta, one), zero, sel(eq(ci, zero), one, r));
        // `clamp(0, 1)` (r is not NaN where the lane is used).
        fmax_c(fmin_c(r, 1.0), 0.0)
    }

    /// `Plastic::prob_specular`.
    #[inline(always)]
    unsafe fn prob_specular(f_i: V, ssw: V) -> V {
        let one = splat(1.0);
        let s = mul(f_i, ssw);
        let d = mul(sub(one, f_i), sub(one, ssw));
        div(s, add(s, d))
    }

    /// `warp::sin_cos_quarter`, lane by lane (the same products and sums).
    #[inline(always)]
    unsafe fn sin_cos_quarter(a: V) -> (V, V) {
        use crate::sampling::warp::{COS_QUARTER, SIN_QUARTER};
        let z = mul(a, a);
        let horner = |k: [f32; 3]| add(mul(add(mul(splat(k[0]), z), splat(k[1])), z), splat(k[2]));
        let s = add(mul(mul(horner(SIN_QUARTER), z), a), a);
        let c = add(
            sub(mul(mul(horner(COS_QUARTER), z), z), mul(splat(0.5), z)),
            splat(1.0),
        );
        (s, c)
    }

    /// `warp::square_to_cosine_hemisphere`, lane by lane: the concentric
    /// map's branch (|x| > |y|) by selects, its division by the larger
    /// coordinate (0 / 0 only at the centre, which is replaced by 0).
    #[inline(always)]
    unsafe fn cosine_hemisphere(u: [V; 2]) -> [V; 3] {
        let zero = splat(0.0);
        let ox = sub(mul(splat(2.0), u[0]), splat(1.0));
        let oy = sub(mul(splat(2.0), u[1]), splat(1.0));
        let centre = and(eq(ox, zero), eq(oy, zero));
        let first = gt(abs(ox), abs(oy));
        let (num, r) = (sel(first, oy, ox), sel(first, ox, oy));
        let (s, c) = sin_cos_quarter(mul(splat(FRAC_PI_4), div(num, r)));
        let x = sel(centre, zero, sel(first, mul(r, c), mul(r, s)));
        let y = sel(centre, zero, sel(first, mul(r, s), mul(r, c)));
        let z = sqrt(fmax_c(sub(splat(1.0), add(mul(x, x), mul(y, y))), 0.0));
        [x, y, z]
    }

    /// The kernel on one block (see the module documentation; the scalar
    /// code it follows is `path::Tracer::scatter_with` with
    /// `AreaLight::sample_li`, `Shape::sample_from`'s area case, the
    /// diffuse BSDF and `spawn_ray`/`spawn_ray_to`).
    /// `WITH_PLASTIC`: the scene has plastic surfaces (without, their
    /// code is left out).
    #[target_feature(enable = "avx2,fma")]
    unsafe fn shade<const WITH_PLASTIC: bool>(
        b: &Block,
        lanes: *const Lane,
        (surfaces, emission): (*const [f32; 4], *const [f32; 4]),
        (threshold, rr, rr_depth): (f32, RussianRoulette, u32),
        out: &mut Out,
    ) {
        use std::mem::{offset_of, size_of};
        let zero = splat(0.0);
        // The lanes' ray and state, gathered (`Lane` is made of 4-byte
        // fields, so its size and their offsets are multiples of 4).
        let idx = _mm256_mullo_epi32(
            _mm256_load_si256(b.lane.as_ptr() as *const __m256i),
            _mm256_set1_epi32((size_of::<Lane>() / 4) as i32),
        );
        let base = lanes as *const f32;
        let gather = |off: usize| V(_mm256_i32gather_ps::<4>(base.add(off / 4), idx));
        let gather3 = |off: usize| [gather(off), gather(off + 4), gather(off + 8)];
        let st_at = |off: usize| offset_of!(Lane, st) + off;
        let ray_d = gather3(offset_of!(Lane, ray) + offset_of!(Ray, d));
        let beta = gather3(st_at(offset_of!(PathState, beta)));
        let split = gather(st_at(offset_of!(PathState, split)));
        let depth = _mm256_castps_si256(gather(st_at(offset_of!(PathState, depth))).0);

        let p = ld3(&b.p);
        let ng = ld3(&b.ng);
        let frame = [ld3(&b.fs), ld3(&b.ft), ld3(&b.fnn)];
        let wi = to_local(&frame, [neg(ray_d[0]), neg(ray_d[1]), neg(ray_d[2])]);
        // The reflectance (and survival probability) and the emission, by
        // surface and light.
        let table = |t: *const [f32; 4], rows: &[u32; 8]| {
            let i = _mm256_slli_epi32::<2>(_mm256_load_si256(rows.as_ptr() as *const __m256i));
            let t = t as *const f32;
            [0, 1, 2, 3].map(|c| V(_mm256_i32gather_ps::<4>(t.add(c), i)))
        };
        let [r0, r1, r2, q_refl] = table(surfaces, &b.surface);
        let rho = [r0, r1, r2];
        let [e0, e1, e2, _] = table(emission, &b.light);
        // The lanes' flags as masks.
        let flags = _mm256_cvtepu8_epi32(_mm_loadl_epi64(b.flags.as_ptr() as *const __m128i));
        let mask = |f: u8| {
            let f = _mm256_set1_epi32(f as i32);
            M(_mm256_castsi256_ps(_mm256_cmpeq_epi32(
                _mm256_and_si256(flags, f),
                f,
            )))
        };
        let sampled = mask(SAMPLED);
        let infinite = mask(INFINITE);
        // A plastic's three further rows, where the block has plastic
        // lanes (masked gathers: only those lanes read them), and its
        // Fresnel reflectance at wi.
        let plastic = mask(PLASTIC);
        let pl = (WITH_PLASTIC && bits(plastic) != 0).then(|| {
            let rows = _mm256_load_si256(b.surface.as_ptr() as *const __m256i);
            let t = surfaces as *const f32;
            let row = |k: i32| {
                let i = _mm256_slli_epi32::<2>(_mm256_add_epi32(rows, _mm256_set1_epi32(k)));
                [0, 1, 2, 3].map(|c| {
                    V(_mm256_mask_i32gather_ps::<4>(
                        _mm256_setzero_ps(),
                        t.add(c),
                        i,
                        plastic.0,
                    ))
                })
            };
            let ([k0, k1, k2, eta], [s0, s1, s2, inv_eta], [eta2, ssw, _, _]) =
                (row(1), row(2), row(3));
            let f_i = fresnel_outside(wi[2], eta, inv_eta);
            Plastic8 {
                k: [k0, k1, k2],
                specular: [s0, s1, s2],
                eta,
                inv_eta,
                eta2,
                f_i,
                p_spec: prob_specular(f_i, ssw),
            }
        });

        // Next-event estimation towards a mesh emitter: the area sample as
        // solid angle (`area_to_solid_angle_dist`), then
        // `AreaLight::sample_li`. Elsewhere the scalar code's light sample.
        let lp = ld3(&b.lp);
        let ln = ld3(&b.ln);
        let d = sub3(lp, p);
        let d2 = dot(d, d);
        let dist = sqrt(d2);
        let cos = abs(div(dot(d, ln), dist));
        let ok = and(gt(cos, zero), gt(d2, zero));
        let pdf = div(mul(ld(&b.inv_area), d2), cos);
        let ok = and_not(ok, le(dist, zero));
        let ok = and(ok, and(gt(pdf, zero), lt(pdf, splat(f32::INFINITY))));
        let wl = div3(d, dist);
        let facing = gt(dot(ln, [neg(wl[0]), neg(wl[1]), neg(wl[2])]), zero);
        let rad = sel3(facing, [e0, e1, e2], [zero; 3]);
        let ok = and_not(ok, is_zero3(rad));
        let ok = sel_m(sampled, mask(LIGHT_OK), ok);
        let wl = sel3(sampled, ld3(&b.wl), wl);
        let rad = sel3(sampled, ld3(&b.rad), rad);
        let pdf = sel(sampled, ld(&b.pdf), pdf);
        // The diffuse BSDF's eval and pdf.
        let wo = to_local(&frame, wl);
        let front = and_not(
            M(_mm256_castsi256_ps(_mm256_set1_epi32(-1))),
            or(le(wi[2], zero), le(wo[2], zero)),
        );
        let mut f = scale3(rho, mul(splat(FRAC_1_PI), wo[2]));
        let mut bsdf_pdf = mul(fmax_c(wo[2], 0.0), splat(FRAC_1_PI));
        if let Some(pl) = &pl {
            // `Plastic::eval` and `pdf`.
            let f_o = fresnel_outside(wo[2], pl.eta, pl.inv_eta);
            let fp = scale3(
                scale3(pl.k, pl.diffuse_factor(f_o)),
                mul(splat(FRAC_1_PI), wo[2]),
            );
            f = sel3(plastic, fp, f);
            let pp = mul(sub(splat(1.0), pl.p_spec), bsdf_pdf);
            bsdf_pdf = sel(plastic, pp, bsdf_pdf);
        }
        let f = sel3(front, f, [zero; 3]);
        let bsdf_pdf = sel(front, bsdf_pdf, zero);
        let ok = and_not(ok, is_zero3(f));
        // The shadow ray (`spawn_ray_to`, or `spawn_ray` along the
        // direction to a light at infinity).
        let so = offset_origin(p, ng, sel3(infinite, wl, sub3(lp, p)));
        let target = sel3(is_zero3(ln), lp, offset_origin(lp, ln, sub3(so, lp)));
        st3(so, &mut out.so);
        st3(sel3(infinite, wl, sub3(target, so)), &mut out.sd);
        out.infinite = bits(infinite);
        // The power heuristic and the contribution.
        let light_pdf = mul(ld(&b.pmf), pdf);
        let (a2, b2) = (mul(light_pdf, light_pdf), mul(bsdf_pdf, bsdf_pdf));
        let w = sel(
            eq(a2, zero),
            zero,
            sel(
                eq(a2, splat(f32::INFINITY)),
                splat(1.0),
                div(a2, add(a2, b2)),
            ),
        );
        let w = sel(mask(DELTA), splat(1.0), w);
        let s = div(mul(w, split), light_pdf);
        st3(scale3(mul3(mul3(beta, f), rad), s), &mut out.contrib);
        out.shadow = bits(ok);

        // Direction sampling (`Diffuse::sample`, `Plastic::sample`).
        let alive_wi = M(_mm256_cmp_ps::<_CMP_NLE_UQ>(wi[2].0, zero.0));
        let mut ws = cosine_hemisphere([ld(&b.u_dir[0]), ld(&b.u_dir[1])]);
        let mut pdf_s = mul(fmax_c(ws[2], 0.0), splat(FRAC_1_PI));
        let mut alive = and(alive_wi, gt(pdf_s, zero));
        let mut weight = rho;
        out.delta = 0;
        if let Some(pl) = &pl {
            let one = splat(1.0);
            // The coating's reflection where u_lobe < P(specular).
            let spec = and(plastic, lt(ld(&b.u_lobe), pl.p_spec));
            let w_spec = scale3(pl.specular, div(pl.f_i, pl.p_spec));
            let f_o = fresnel_outside(ws[2], pl.eta, pl.inv_eta);
            let w_diff = div3(scale3(pl.k, pl.diffuse_factor(f_o)), sub(one, pl.p_spec));
            let pdf_d = mul(sub(one, pl.p_spec), pdf_s);
            let alive_p = and(alive_wi, or(spec, gt(pdf_d, zero)));
            weight = sel3(plastic, sel3(spec, w_spec, w_diff), weight);
            pdf_s = sel(plastic, sel(spec, pl.p_spec, pdf_d), pdf_s);
            alive = sel_m(plastic, alive_p, alive);
            ws = sel3(spec, [neg(wi[0]), neg(wi[1]), wi[2]], ws);
            out.delta = bits(spec);
        }
        let ww = [
            add(
                add(mul(frame[0][0], ws[0]), mul(frame[1][0], ws[1])),
                mul(frame[2][0], ws[2]),
            ),
            add(
                add(mul(frame[0][1], ws[0]), mul(frame[1][1], ws[1])),
                mul(frame[2][1], ws[2]),
            ),
            add(
                add(mul(frame[0][2], ws[0]), mul(frame[1][2], ws[1])),
                mul(frame[2][2], ws[2]),
            ),
        ];
        let mut nb = mul3(beta, weight);
        st3(offset_origin(p, ng, ww), &mut out.o);
        st3(ww, &mut out.d);
        st(pdf_s, &mut out.pdf);
        // Russian roulette.
        if rr != RussianRoulette::Off {
            // depth + 1 >= rr_depth (unsigned).
            let d1 = _mm256_add_epi32(depth, _mm256_set1_epi32(1));
            let rr_on =
                _mm256_cmpeq_epi32(_mm256_max_epu32(d1, _mm256_set1_epi32(rr_depth as i32)), d1);
            let rr_on = M(_mm256_castsi256_ps(rr_on));
            let eta = mul(gather(st_at(offset_of!(PathState, eta))), splat(1.0));
            let q = match rr {
                RussianRoulette::Reflectance => q_refl,
                _ => fmin_c(mul(mul(max_element(nb), eta), eta), 0.95),
            };
            let dead = and(rr_on, ge(ld(&b.u_rr), q));
            alive = and_not(alive, dead);
            nb = sel3(rr_on, div3(nb, q), nb);
        }
        let m = max_element(nb);
        alive = and_not(alive, le(m, zero));
        if threshold > 0.0 {
            alive = and_not(alive, lt(m, splat(threshold)));
        }
        st3(nb, &mut out.beta);
        out.alive = bits(alive);
    }
}

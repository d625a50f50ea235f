//! `path`: unidirectional path tracing with next-event estimation and BSDF
//! sampling combined by multiple importance sampling, and Russian
//! roulette, as Mitsuba 3's `path` integrator; every part is a switch.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `max_depth` | integer | -1 (unlimited); 1 = emitters only, 2 = direct light |
//! | `rr_depth` | integer | 5: depth from which Russian roulette may end paths |
//! | `hide_emitters` | boolean | false |
//! | `rr` | string | `throughput`, `reflectance` or `off` ([`RussianRoulette`]) |
//! | `radiance_threshold` | float | 0 (off): end paths whose throughput falls below it (biased) |
//! | `hemisphere` | string | `cosine` or `uniform` at diffuse surfaces ([`Hemisphere`]) |
//! | `nee` | boolean | true: next-event estimation (light sampling) |
//! | `mis` | string | `power`, `balance` or `off` ([`Mis`]) |
//! | `light_sampler` | string | `skip-constant` (default; as `uniform`, but a constant environment is left to BSDF sampling), `uniform` (Mitsuba 3's) or `power`: how NEE picks a light ([`LightSampler`]) |
//! | `mis_compensation` | boolean | true: environment maps are light-sampled by their luminance above the mean, leaving the rest to BSDF sampling (Karlík et al. 2019, [`crate::scene::light::EnvironmentMap`]); false: by their full luminance (Mitsuba 3) |
//! | `envmap_cosine` | boolean | true: at reflecting surfaces, an environment map's light samples follow the map times the cosine to the surface normal (tables for the four largest planes and for cells of normals, [`crate::scene::light::normal_tables`], where the map gains from them); false: the map alone (Mitsuba 3) |
//! | `sheet_shadows` | boolean | true: shadow rays pass through thin dielectric sheets (`thindielectric`), carrying their straight transmittance, and a BSDF sample through a sheet keeps the MIS state of the vertex before it ([`crate::scene::Scene::transmittance`]); false: a sheet blocks shadow rays, as in Mitsuba 3 |
//! | `light_samples` | string | `auto` (default), `all` or `one`: whether NEE takes a sample of every light at each vertex or chooses one ([`LightSamples`]) |
//! | `delta_lights` | string | `auto` (default), `all` or `choose`: whether NEE takes every point, spot and directional light at each vertex, apart from the light it picks ([`DeltaLights`]) |
//! | `wavefront` | boolean | true: a tile's paths in lockstep, common shading eight lanes wide ([`super::wavefront`]; the same image bit for bit), where the scene has a diffuse or smooth plastic surface (else path by path); false: path by path |
//!
//! With `nee` off, emitters count only when a BSDF-sampled ray hits them
//! (delta lights are then invisible). With `mis` off, light sampling
//! takes all the direct light it can sample and BSDF sampling the rest.
//!
//! The same code traces the `stochastic` integrator's trees
//! ([`super::stochastic`]); with branching factor 1 it is this path
//! tracer, bit for bit.

use super::hemisphere::Hemisphere;
use super::mis::Mis;
use super::roulette::RussianRoulette;
use super::stochastic::Branching;
use super::Counters;
use crate::geometry::ray::spawn_ray;
use crate::geometry::Ray;
use crate::sampling::SampleStream;
use crate::scene::bsdf::{Bsdf, BsdfContext};
use crate::scene::light::{
    DeltaLights, Light, LightContext, LightDistribution, LightSampler, LightSamples, NO_TABLE,
};
use crate::scene::Scene;
use glam::Vec3;

/// Settings of the path tracer.
#[derive(Clone, Debug)]
pub struct PathIntegrator {
    /// Longest path in segments (-1: unlimited).
    pub max_depth: i32,
    /// Depth from which Russian roulette applies.
    pub rr_depth: u32,
    /// Do not show emitters seen directly by the camera.
    pub hide_emitters: bool,
    /// The Russian roulette rule.
    pub rr: RussianRoulette,
    /// End paths whose throughput (largest channel) falls below this
    /// (0: never). Biased.
    pub radiance_threshold: f32,
    /// Direction sampling at diffuse surfaces.
    pub hemisphere: Hemisphere,
    /// Next-event estimation.
    pub nee: bool,
    /// How light and BSDF sampling are combined.
    pub mis: Mis,
    /// How next-event estimation picks a light.
    pub light_sampler: LightSampler,
    /// Whether next-event estimation takes every delta light at each
    /// vertex, apart from the light it picks.
    pub delta_lights: DeltaLights,
    /// Whether next-event estimation takes a sample of every light at each
    /// vertex instead of choosing one.
    pub light_samples: LightSamples,
    /// Environment maps sample by their luminance above the mean (MIS
    /// compensation, [`crate::scene::light::EnvironmentMap`]); false: by
    /// their full luminance, as Mitsuba 3.
    pub mis_compensation: bool,
    /// At reflecting surfaces, environment maps sample by their luminance
    /// times the cosine to the surface normal
    /// ([`crate::scene::Scene::env_table`]); false: everywhere by their
    /// luminance alone, as Mitsuba 3. Off with `mis_compensation` off
    /// (whose light densities cover every direction).
    pub envmap_cosine: bool,
    /// Shadow rays pass through thin dielectric sheets with their straight
    /// transmittance ([`crate::scene::Scene::transmittance`]); false: sheets
    /// block them, as in Mitsuba 3.
    pub sheet_shadows: bool,
    /// Render a tile's paths in lockstep ([`super::wavefront`]) where the
    /// render loop can (splatting, not adaptive); the image is the same.
    pub wavefront: bool,
}

impl Default for PathIntegrator {
    fn default() -> Self {
        PathIntegrator {
            max_depth: -1,
            rr_depth: 5,
            hide_emitters: false,
            rr: RussianRoulette::Throughput,
            radiance_threshold: 0.0,
            hemisphere: Hemisphere::Cosine,
            nee: true,
            mis: Mis::Power,
            light_sampler: LightSampler::SkipConstant,
            delta_lights: DeltaLights::Auto,
            light_samples: LightSamples::Auto,
            mis_compensation: true,
            envmap_cosine: true,
            sheet_shadows: true,
            wavefront: true,
        }
    }
}

/// The state of a path (or of one branch of a tree) leaving a vertex.
#[derive(Clone, Copy)]
pub(crate) struct PathState {
    /// Path throughput (without the branching factors).
    pub(crate) beta: Vec3,
    /// Product of 1/B over the branchings above (1 for a path).
    pub(crate) split: f32,
    /// Product of relative indices of refraction.
    pub(crate) eta: f32,
    /// Segments traced so far.
    pub(crate) depth: u32,
    /// Index of the next vertex among those of its depth in the tree.
    pub(crate) index: u32,
    /// The previous scattering event, for MIS on emitters hit by chance.
    pub(crate) prev_delta: bool,
    pub(crate) prev_pdf: f32,
    pub(crate) prev_p: glam::Vec3,
    /// The table the previous vertex sampled environment maps from
    /// ([`Scene::env_table`]; `NO_TABLE` where none).
    pub(crate) prev_table: u16,
}

impl PathState {
    /// The state of a path leaving the camera along `ray`.
    #[inline]
    pub(crate) fn camera(ray: &Ray) -> PathState {
        PathState {
            beta: Vec3::ONE,
            split: 1.0,
            eta: 1.0,
            depth: 0,
            index: 0,
            prev_delta: true,
            prev_pdf: 0.0,
            prev_p: ray.o,
            prev_table: NO_TABLE,
        }
    }
}

impl Tracer<'_, '_, '_> {
    /// The map coordinates of `ray`'s direction on each environment map
    /// among the infinite lights, appended to `out` (their texels
    /// prefetched): the first pass of [`Self::environment`] over the paths
    /// that escaped in a bounce.
    #[inline]
    pub(crate) fn environment_coords(
        scene: &Scene,
        ray: &Ray,
        out: &mut Vec<crate::scene::light::EnvCoords>,
    ) {
        for &li in &scene.infinite_lights {
            if let Some(env) = scene.lights[li as usize].as_envmap() {
                out.push(env.coords_prefetched(ray.d));
            }
        }
    }

    /// What a path that escaped along `ray` (where [`Self::hit`] said so)
    /// receives from the infinite lights, added to `l`; the environment
    /// maps' coordinates are taken from `coords`, in
    /// [`Self::environment_coords`]' order (None: the scene has no
    /// environment map, and nothing was batched).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn environment(
        it: &PathIntegrator,
        scene: &Scene,
        lights: &LightContext,
        ray: &Ray,
        st: &PathState,
        l: &mut Vec3,
        mut coords: Option<&mut dyn Iterator<Item = crate::scene::light::EnvCoords>>,
    ) {
        let dist = it.light_choice(scene);
        for &li in &scene.infinite_lights {
            let light = &scene.lights[li as usize];
            let env = match coords.as_mut() {
                Some(c) => light.as_envmap().map(|env| {
                    let env = env.for_context(lights).table(st.prev_table);
                    (env, c.next().expect("coordinates"))
                }),
                None => None,
            };
            let (le, w) = if st.prev_delta || !it.nee {
                match env {
                    Some((env, c)) => (env.eval_at_coords(c), 1.0),
                    None => (light.environment(ray.d), 1.0),
                }
            } else {
                let (le, pdf) = match env {
                    Some((env, c)) => env.eval_pdf_at_coords(c),
                    None => environment_pdf(light.as_ref(), lights, st, ray.d),
                };
                let pdf = dist.pmf(li as usize) * pdf;
                (le, it.mis.bsdf_weight(st.prev_pdf, pdf))
            };
            *l += st.beta * le * (w * st.split);
        }
    }
}

/// The radiance of infinite light `light` along `d` and the density of its
/// light samples there, as the vertex that `st` left sampled them (from its
/// table by plane or normal, where it had one).
#[inline]
fn environment_pdf(
    light: &dyn Light,
    lights: &LightContext,
    st: &PathState,
    d: Vec3,
) -> (Vec3, f32) {
    match light.as_envmap() {
        Some(env) if st.prev_table != NO_TABLE => {
            env.for_context(lights).table(st.prev_table).eval_pdf(d)
        }
        _ => light.environment_pdf(lights, st.prev_p, d),
    }
}

/// [`Scene::env_table`] where `enabled` and the light densities need not
/// cover every direction (the tables leave the side below out).
#[inline]
pub(crate) fn env_table_at(
    enabled: bool,
    scene: &Scene,
    lights: &LightContext,
    its: &crate::scene::Intersection,
    wi_world: Vec3,
) -> u16 {
    if enabled && !lights.complete_light_pdfs {
        scene.env_table(its, wi_world)
    } else {
        NO_TABLE
    }
}

/// What a vertex's light samples need besides the light: the table its
/// environment-map samples come from ([`Scene::env_table`]) and how many
/// thin dielectric sheets its shadow rays may cross ([`max_sheets`]).
#[derive(Clone, Copy)]
pub(crate) struct VertexLights {
    pub(crate) env_table: u16,
    pub(crate) max_sheets: u32,
}

/// How many thin dielectric sheets a shadow ray from a vertex reached at
/// `depth` may cross ([`Scene::transmittance`]): as many as a BSDF-sampled
/// path through them could before `max_depth` (`u32::MAX`: unlimited; the
/// k-th sheet scatters where `depth + k + 1 < max_depth`); 0 where shadow
/// rays stop at sheets (`enabled` false).
#[inline]
pub(crate) fn max_sheets(enabled: bool, max_depth: u32, depth: u32) -> u32 {
    if enabled {
        max_depth.saturating_sub(depth.saturating_add(2))
    } else {
        0
    }
}

impl PathIntegrator {
    /// The table of environment-map light samples at the vertex `its`
    /// seen from `wi_world` ([`Scene::env_table`]), where this
    /// integrator uses them; `NO_TABLE` elsewhere.
    #[inline]
    pub(crate) fn env_table(
        &self,
        scene: &Scene,
        lights: &LightContext,
        its: &crate::scene::Intersection,
        wi_world: Vec3,
    ) -> u16 {
        env_table_at(self.uses_env_tables(), scene, lights, its, wi_world)
    }

    /// Whether environment maps take their light samples from tables by
    /// plane or normal where the vertex has one ([`Self::env_table`]).
    #[inline]
    pub(crate) fn uses_env_tables(&self) -> bool {
        self.envmap_cosine && self.mis_compensation
    }

    /// Whether next-event estimation takes every delta light of `scene`
    /// at each vertex ([`Scene::samples_delta_lights_apart`]).
    #[inline]
    pub fn delta_lights_apart(&self, scene: &Scene) -> bool {
        scene.samples_delta_lights_apart(self.light_sampler, self.delta_lights)
    }

    /// Whether next-event estimation takes a sample of every light of
    /// `scene` at each vertex ([`Scene::samples_every_light`]).
    #[inline]
    pub fn every_light(&self, scene: &Scene) -> bool {
        scene.samples_every_light(self.light_sampler, self.light_samples)
    }

    /// The distribution next-event estimation picks its light from, whose
    /// probabilities the MIS weights of emitters found by BSDF samples
    /// read: probability 1 for each light where every light is sampled,
    /// else the choice over every light, or over the others where the
    /// delta lights are sampled apart.
    #[inline]
    pub fn light_choice<'s>(&self, scene: &'s Scene) -> &'s LightDistribution {
        if self.every_light(scene) {
            scene.light_selection_every(self.light_sampler)
        } else if self.delta_lights_apart(scene) {
            scene.light_selection_without_delta(self.light_sampler)
        } else {
            scene.light_selection(self.light_sampler)
        }
    }

    /// One path's estimate of the radiance arriving along `ray`.
    pub fn radiance(
        &self,
        scene: &Scene,
        lights: &LightContext,
        ray: Ray,
        stream: &mut SampleStream,
        counters: &mut Counters,
    ) -> Vec3 {
        self.radiance_branching(scene, lights, ray, stream, counters, Branching::NONE)
    }

    /// The estimate of a tree that branches `branching.factor` ways at its
    /// first `branching.depth` vertices (a path for factor 1).
    pub(crate) fn radiance_branching(
        &self,
        scene: &Scene,
        lights: &LightContext,
        ray: Ray,
        stream: &mut SampleStream,
        counters: &mut Counters,
        branching: Branching,
    ) -> Vec3 {
        if self.max_depth == 0 {
            return Vec3::ZERO;
        }
        let mut l = Vec3::ZERO;
        let state = PathState::camera(&ray);
        let mut t = Tracer {
            it: self,
            scene,
            lights,
            stream,
            counters,
            branching,
            max_depth: if self.max_depth < 0 {
                u32::MAX
            } else {
                self.max_depth as u32
            },
        };
        t.trace(ray, state, &mut l);
        l
    }
}

pub(crate) struct Tracer<'a, 'b, 's> {
    pub(crate) it: &'a PathIntegrator,
    pub(crate) scene: &'a Scene,
    pub(crate) lights: &'a LightContext<'a>,
    pub(crate) stream: &'b mut SampleStream<'s>,
    pub(crate) counters: &'b mut Counters,
    pub(crate) branching: Branching,
    pub(crate) max_depth: u32,
}

impl Tracer<'_, '_, '_> {
    /// Follows one path from `ray`, adding its contributions to `l`; at a
    /// branching vertex recurses into each branch.
    fn trace(&mut self, mut ray: Ray, mut st: PathState, l: &mut Vec3) {
        let scene = self.scene;
        let lights = self.lights;
        let it = self.it;
        let dist = it.light_choice(scene);
        loop {
            self.counters.rays += 1;
            let visible = !(st.depth == 0 && it.hide_emitters);
            let Some(its) = scene.intersect_shading(&ray) else {
                if visible {
                    for &li in &scene.infinite_lights {
                        let light = &scene.lights[li as usize];
                        let (le, w) = if st.prev_delta || !it.nee {
                            (light.environment(ray.d), 1.0)
                        } else {
                            let (le, pdf) = environment_pdf(light.as_ref(), lights, &st, ray.d);
                            let pdf = dist.pmf(li as usize) * pdf;
                            (le, it.mis.bsdf_weight(st.prev_pdf, pdf))
                        };
                        *l += st.beta * le * (w * st.split);
                    }
                }
                return;
            };
            let shape = &scene.shapes[its.shape as usize];
            let hit = &its.hit;
            let wi_world = -ray.d;

            // Emission found by BSDF sampling (or seen by the camera).
            if let (Some(li), true) = (shape.light, visible) {
                let light = &scene.lights[li as usize];
                let le = light.radiance(hit.shading.n, wi_world);
                if le != Vec3::ZERO {
                    let w = if st.prev_delta || !it.nee {
                        1.0
                    } else {
                        let pdf =
                            dist.pmf(li as usize) * light.pdf_li(lights, st.prev_p, hit.p, hit.n);
                        it.mis.bsdf_weight(st.prev_pdf, pdf)
                    };
                    *l += st.beta * le * (w * st.split);
                }
            }
            if st.depth + 1 >= self.max_depth {
                return;
            }
            let branches = self.branching.branches_at(st.depth);
            if branches == 1 {
                match self.scatter(&its, wi_world, &st, st.index, st.split, l) {
                    Some((r, s)) => {
                        ray = r;
                        st = s;
                    }
                    None => return,
                }
            } else {
                let split = st.split / branches as f32;
                for c in 0..branches {
                    let edge = st.index * branches + c;
                    if let Some((r, s)) = self.scatter(&its, wi_world, &st, edge, split, l) {
                        self.trace(r, s, l);
                    }
                }
                return;
            }
        }
    }

    /// The first half of a vertex, for the wavefront: casts `ray`, adds
    /// what it finds by chance (an emitter where it hits one) to `l`, and
    /// gives the hit where the path goes on to scatter (false where it
    /// escaped or reached `max_depth`). Where it escaped towards infinite
    /// lights it sets `escaped`: the caller then adds their radiance with
    /// [`Self::environment`] (in batches, for the environment maps' cache
    /// misses). The hit is written into `its`
    /// ([`Scene::intersect_shading_into`]); true where the path goes on.
    /// The same operations as the top of [`Self::trace`]'s loop, which
    /// keeps its own copy: calling this there cost the scalar tracer 0.7 %
    /// more instructions (callgrind, Cornell box); `tests/wavefront.rs`
    /// checks that the two agree.
    #[inline(always)]
    pub(crate) fn hit(
        &mut self,
        ray: &Ray,
        st: &PathState,
        l: &mut Vec3,
        escaped: &mut bool,
        its: &mut crate::scene::Intersection,
    ) -> bool {
        let scene = self.scene;
        let lights = self.lights;
        let it = self.it;
        let dist = it.light_choice(scene);
        self.counters.rays += 1;
        let visible = !(st.depth == 0 && it.hide_emitters);
        if !scene.intersect_shading_into(ray, its) {
            if visible && !scene.infinite_lights.is_empty() {
                *escaped = true;
            }
            return false;
        }
        let shape = &scene.shapes[its.shape as usize];
        let hit = &its.hit;
        let wi_world = -ray.d;

        // Emission found by BSDF sampling (or seen by the camera).
        if let (Some(li), true) = (shape.light, visible) {
            let light = &scene.lights[li as usize];
            let le = light.radiance(hit.shading.n, wi_world);
            if le != Vec3::ZERO {
                let w = if st.prev_delta || !it.nee {
                    1.0
                } else {
                    let pdf = dist.pmf(li as usize) * light.pdf_li(lights, st.prev_p, hit.p, hit.n);
                    it.mis.bsdf_weight(st.prev_pdf, pdf)
                };
                *l += st.beta * le * (w * st.split);
            }
        }
        st.depth + 1 < self.max_depth
    }

    /// [`Self::scatter`] of a path (no branching) out of line: the
    /// wavefront's call for the vertices its kernel does not take.
    #[inline(never)]
    pub(crate) fn scatter_path(
        &mut self,
        its: &crate::scene::Intersection,
        wi_world: Vec3,
        st: &PathState,
        l: &mut Vec3,
    ) -> Option<(Ray, PathState)> {
        self.scatter(its, wi_world, st, st.index, st.split, l)
    }

    /// One branch leaving the vertex `its`: next-event estimation, then
    /// the sampled direction of the next segment and Russian roulette.
    /// `edge` numbers the branch among those leaving vertices of this
    /// depth (it picks the branch's dimensions); `split` is its weight.
    #[inline]
    fn scatter(
        &mut self,
        its: &crate::scene::Intersection,
        wi_world: Vec3,
        st: &PathState,
        edge: u32,
        split: f32,
        l: &mut Vec3,
    ) -> Option<(Ray, PathState)> {
        self.counters.vertices += 1;
        // The commonest BSDF without dynamic dispatch (the same operations).
        if let Some(diffuse) = self.scene.diffuse_bsdf(its.shape) {
            return self.scatter_with(diffuse, its, wi_world, st, edge, split, l);
        }
        let shape = &self.scene.shapes[its.shape as usize];
        let bsdf = self.scene.bsdfs[shape.bsdf as usize].as_ref();
        self.scatter_with(bsdf, its, wi_world, st, edge, split, l)
    }

    /// The delta lights' next-event estimates at the vertex `its` (seen
    /// from `wi_world`), added to `l`: what [`Self::scatter`] adds before
    /// its light sample where the delta lights are sampled apart, for the
    /// wavefront's kernel, which takes the rest of the vertex.
    pub(crate) fn delta_lights_at(
        &mut self,
        its: &crate::scene::Intersection,
        wi_world: Vec3,
        st: &PathState,
        l: &mut Vec3,
    ) {
        let wi = its.hit.shading.to_local(wi_world);
        // Delta lights read no environment-map table.
        let at = VertexLights {
            env_table: NO_TABLE,
            max_sheets: max_sheets(self.it.sheet_shadows, self.max_depth, st.depth),
        };
        if let Some(diffuse) = self.scene.diffuse_bsdf(its.shape) {
            return self.delta_lights_with(diffuse, its, wi, at, st.beta, st.split, l);
        }
        let shape = &self.scene.shapes[its.shape as usize];
        let bsdf = self.scene.bsdfs[shape.bsdf as usize].as_ref();
        self.delta_lights_with(bsdf, its, wi, at, st.beta, st.split, l)
    }

    /// Each delta light's sample at `its` (local direction `wi`, the
    /// vertex's `at`), with throughput `beta` and branch weight `split`,
    /// added to `l`.
    #[allow(clippy::too_many_arguments)]
    fn delta_lights_with<B: Bsdf + ?Sized>(
        &mut self,
        bsdf: &B,
        its: &crate::scene::Intersection,
        wi: Vec3,
        at: VertexLights,
        beta: Vec3,
        split: f32,
        l: &mut Vec3,
    ) {
        // A delta light's sample reads no random numbers, and has weight
        // 1: no other strategy samples it.
        for &li in &self.scene.delta_lights {
            let light = (li as usize, 1.0);
            let u = glam::Vec2::ZERO;
            self.light_sample_with(bsdf, its, wi, light, at, u, beta, split, l);
        }
    }

    /// The next-event estimate of light `li` (chosen with probability
    /// `pmf`) at `its` (local direction `wi`, the vertex's `at`) from the
    /// sample `u`, with
    /// throughput `beta` and branch weight `split`, added to `l`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn light_sample_with<B: Bsdf + ?Sized>(
        &mut self,
        bsdf: &B,
        its: &crate::scene::Intersection,
        wi: Vec3,
        (li, pmf): (usize, f32),
        at: VertexLights,
        u: glam::Vec2,
        beta: Vec3,
        split: f32,
        l: &mut Vec3,
    ) {
        let (scene, it, hit) = (self.scene, self.it, &its.hit);
        let light = &scene.lights[li];
        let ls = match (light.as_area(), light.as_envmap()) {
            (Some(area), _) => area.sample_li(self.lights, hit.p, u),
            (None, Some(env)) if at.env_table != NO_TABLE => env
                .for_context(self.lights)
                .table(at.env_table)
                .sample_li(self.lights, hit.p, u),
            _ => light.sample_li(self.lights, hit.p, u),
        };
        // A light sample facing away (zero radiance) needs no BSDF.
        let Some(ls) = ls.filter(|ls| ls.radiance != Vec3::ZERO && ls.pdf > 0.0) else {
            return;
        };
        let ctx = BsdfContext {
            uv: hit.uv,
            ..Default::default()
        };
        let wo = hit.shading.to_local(ls.wi);
        let (f, bsdf_pdf) = it.hemisphere.eval_pdf(bsdf, &ctx, wi, wo);
        if f == Vec3::ZERO {
            return;
        }
        let shadow = ls.shadow_ray(hit.p, hit.n);
        self.counters.rays += 1;
        let tr = scene.transmittance(&shadow, at.max_sheets);
        if tr != Vec3::ZERO {
            let light_pdf = pmf * ls.pdf;
            let w = if ls.delta {
                1.0
            } else {
                it.mis.light_weight(light_pdf, bsdf_pdf)
            };
            *l += beta * f * ls.radiance * (w * split / light_pdf) * tr;
        }
    }

    /// [`Self::scatter`] at a surface with the BSDF `bsdf`.
    #[allow(clippy::too_many_arguments)]
    fn scatter_with<B: Bsdf + ?Sized>(
        &mut self,
        bsdf: &B,
        its: &crate::scene::Intersection,
        wi_world: Vec3,
        st: &PathState,
        edge: u32,
        split: f32,
        l: &mut Vec3,
    ) -> Option<(Ray, PathState)> {
        let scene = self.scene;
        let it = self.it;
        let dist = it.light_choice(scene);
        let hit = &its.hit;
        let ctx = BsdfContext {
            uv: hit.uv,
            ..Default::default()
        };
        let frame = &hit.shading;
        let wi = frame.to_local(wi_world);
        let u = self
            .stream
            .next_bounce(self.branching.block(st.depth, edge));
        let (u_light, u_light_point) = (u.light_choice, u.light_point);
        let (u_lobe, u_dir, u_rr) = (u.bsdf_lobe, u.bsdf_direction, u.russian_roulette);
        let beta = st.beta;

        // Next-event estimation: every delta light where they are sampled
        // apart (no random numbers: the bounce's dimensions are the same),
        // then the light picked from the others.
        let every = it.nee && !bsdf.is_delta() && it.every_light(scene);
        let at = VertexLights {
            env_table: it.env_table(scene, self.lights, its, wi_world),
            max_sheets: max_sheets(it.sheet_shadows, self.max_depth, st.depth),
        };
        if it.nee && !bsdf.is_delta() && (every || it.delta_lights_apart(scene)) {
            self.delta_lights_with(bsdf, its, wi, at, beta, split, l);
        }
        if it.nee && !bsdf.is_delta() {
            if every {
                for li in dist.every_light() {
                    let light = (li, 1.0);
                    self.light_sample_with(bsdf, its, wi, light, at, u_light_point, beta, split, l);
                }
            } else if let Some(chosen) = dist.sample(u_light) {
                self.light_sample_with(bsdf, its, wi, chosen, at, u_light_point, beta, split, l);
            }
        }

        // Direction sampling for the next segment.
        let bs = it.hemisphere.sample(bsdf, &ctx, wi, u_lobe, u_dir)?;
        let wo_world = frame.to_world(bs.wo);
        let mut next = PathState {
            beta: beta * bs.weight,
            split,
            eta: st.eta * bs.eta,
            depth: st.depth + 1,
            index: edge,
            prev_delta: bs.delta,
            prev_pdf: bs.pdf,
            prev_p: hit.p,
            prev_table: at.env_table,
        };
        // Straight through a sheet whose shadow rays carry light: the path
        // goes on as the vertex before it left (its MIS state), since that
        // vertex's light samples reached what lies beyond the sheet too.
        if it.sheet_shadows && bs.delta && bs.wo == -wi && scene.is_sheet(its.shape) {
            next.prev_delta = st.prev_delta;
            next.prev_pdf = st.prev_pdf;
            next.prev_p = st.prev_p;
            next.prev_table = st.prev_table;
        }
        let ray = spawn_ray(hit.p, hit.n, wo_world);

        // Russian roulette (unbiased: survivors are reweighted by 1/q).
        if next.depth >= it.rr_depth && it.rr != RussianRoulette::Off {
            let albedo = if it.rr == RussianRoulette::Reflectance {
                bsdf.albedo(&ctx)
            } else {
                Vec3::ZERO
            };
            let q = it.rr.survival(next.beta, next.eta, albedo);
            if u_rr >= q {
                return None;
            }
            next.beta /= q;
        }
        if next.beta.max_element() <= 0.0 {
            return None;
        }
        if it.radiance_threshold > 0.0 && next.beta.max_element() < it.radiance_threshold {
            return None;
        }
        Some((ray, next))
    }
}

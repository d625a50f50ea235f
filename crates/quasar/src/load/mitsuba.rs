//! Builds a renderable scene from a parsed Mitsuba 3 XML tree: camera,
//! film, sampler, integrator, shapes, BSDFs and emitters, with Mitsuba's
//! plugin names, parameter names and defaults.
//!
//! Plugins that would change the image and that Quasar does not have yet
//! are errors naming file, line and element; harmless ones (an unknown
//! `rfilter`, a sampler Quasar substitutes) are warnings.

use super::mesh::{self, MeshData};
use super::serialized;
use super::xml::{self, Child, Node};
use crate::error::{Error, Location, Result};
use crate::film::image_io;
use crate::film::Filter;
use crate::geometry::shape::{Disk, Sphere, TriangleMesh};
use crate::geometry::{Shape, ShapeGeometry};
use crate::integrator::{Integrator, OPTION_NAMES};
use crate::render::{FilmSpec, RenderJob};
use crate::sampling::{make_sampler, Randomize, Sampler, SamplerConfig};
use crate::scene::bsdf::microfacet::{MicrofacetDistribution, MicrofacetType};
use crate::scene::bsdf::{
    conductor_ior, Bsdf, Diffuse, Plastic, RoughConductor, RoughDielectric, RoughPlastic,
    SmoothConductor, SmoothDielectric, ThinDielectric, TwoSided,
};
use crate::scene::camera::{horizontal_fov, Camera, FovAxis};
use crate::scene::light::{
    AreaLight, ConstantEnvironment, DirectionalLight, EnvironmentMap, Light, PointLight, SpotLight,
};
use crate::scene::spectrum::{read_spectrum_file, spectrum_to_rgb, SpectrumUse};
use crate::scene::texture::{
    BitmapTexture, Checkerboard, FilterType, Texture, UvTransform, WrapMode,
};
use crate::scene::Scene;
use glam::{Affine3A, Mat3, Mat4, Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// Options of the loader.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `-D name=value` definitions overriding the scene's `<default>`s.
    pub defines: Vec<(String, String)>,
    /// Intersect every triangle as a triangle: no pairs of triangles
    /// tested as one parallelogram ([`Scene::with_accel`]; the default,
    /// false, pairs them).
    pub triangles_only: bool,
}

/// The sampler a scene asks for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SamplerSpec {
    /// Sampler name.
    pub name: String,
    /// Samples per pixel (`sample_count`).
    pub spp: u32,
    /// Seed.
    pub seed: u64,
    /// Randomization of deterministic point sets.
    pub randomize: Randomize,
    /// Jitter within strata (Mitsuba's `jitter`).
    pub jitter: bool,
}

impl SamplerSpec {
    fn new(name: &str, spp: u32, seed: u64) -> Self {
        SamplerSpec {
            name: name.into(),
            spp,
            seed,
            randomize: Randomize::Default,
            jitter: true,
        }
    }
}

/// A loaded scene with everything needed to render it.
pub struct LoadedScene {
    /// Geometry, materials, lights.
    pub scene: Scene,
    /// The sensor.
    pub camera: Camera,
    /// The sensor's field of view in degrees along `fov_axis`, as given.
    pub fov: (f32, FovAxis),
    /// Film size, crop and filter.
    pub film: FilmSpec,
    /// The sampler the file asks for.
    pub sampler_spec: SamplerSpec,
    /// The sampler instance (from `sampler_spec`).
    pub sampler: Box<dyn Sampler>,
    /// The integrator.
    pub integrator: Integrator,
    /// Things the user should know (substitutions, ignored properties).
    pub warnings: Vec<String>,
}

impl LoadedScene {
    /// The render job for this scene.
    pub fn job(&self) -> RenderJob<'_> {
        RenderJob {
            scene: &self.scene,
            camera: &self.camera,
            film: &self.film,
            sampler: self.sampler.as_ref(),
            integrator: &self.integrator,
        }
    }

    /// Replaces the sampler, built for the current film size.
    pub fn set_sampler(&mut self, spec: SamplerSpec) -> Result<()> {
        self.sampler =
            build_sampler(&spec, &self.film, &mut self.warnings).map_err(Error::Usage)?;
        self.sampler_spec = spec;
        Ok(())
    }
}

fn build_sampler(
    spec: &SamplerSpec,
    film: &FilmSpec,
    warnings: &mut Vec<String>,
) -> Result<Box<dyn Sampler>, String> {
    let config = SamplerConfig {
        spp: spec.spp,
        seed: spec.seed,
        randomize: spec.randomize,
        resolution: (film.width, film.height),
        jitter: spec.jitter,
    };
    make_sampler(&spec.name, &config, warnings)
}

/// Loads a Mitsuba 3 scene file.
pub fn load_scene_file(path: &Path, options: &LoadOptions) -> Result<LoadedScene> {
    let parsed = xml::parse_file(path, &options.defines)?;
    build(parsed, options)
}

/// Loads a Mitsuba 3 scene held in memory as if it were the file
/// `virtual_path` (relative paths resolve against its directory).
pub fn load_scene_str(
    text: &str,
    virtual_path: &Path,
    options: &LoadOptions,
) -> Result<LoadedScene> {
    let parsed = xml::parse_str(text, virtual_path, &options.defines)?;
    build(parsed, options)
}

struct Builder {
    warnings: Vec<String>,
    shapes: Vec<Shape>,
    bsdfs: Vec<Arc<dyn Bsdf>>,
    bsdf_cache: HashMap<*const Node, u32>,
    lights: Vec<Box<dyn Light>>,
    default_bsdf: Option<u32>,
    /// Textures already built, by node (a `<ref>`ed texture is loaded once).
    texture_cache: HashMap<*const Node, Texture>,
}

impl Builder {
    fn warn_unused(&mut self, node: &Node, known: &[&str]) {
        for name in node.unused_props(known) {
            let p = node.prop(name).unwrap();
            self.warnings.push(format!(
                "{}: property '{}' of {} is not used",
                p.location,
                name,
                node.location.element.as_deref().unwrap_or(&node.tag)
            ));
        }
    }
}

fn build(parsed: xml::ParsedScene, options: &LoadOptions) -> Result<LoadedScene> {
    let root = parsed.root;
    let mut b = Builder {
        warnings: parsed.warnings,
        shapes: Vec::new(),
        bsdfs: Vec::new(),
        bsdf_cache: HashMap::new(),
        lights: Vec::new(),
        default_bsdf: None,
        texture_cache: HashMap::new(),
    };
    let mut sensor: Option<&Child> = None;
    let mut integrator_node: Option<&Child> = None;
    for child in &root.children {
        match child.tag.as_str() {
            "sensor" => {
                if sensor.is_some() {
                    b.warnings.push(format!(
                        "{}: more than one sensor; using the first",
                        child.location
                    ));
                } else {
                    sensor = Some(child);
                }
            }
            "integrator" => integrator_node = Some(child),
            "shape" => build_shape(&mut b, child)?,
            "emitter" => build_free_emitter(&mut b, child)?,
            // Definitions used through references.
            "bsdf" | "texture" | "spectrum" | "rfilter" | "film" | "sampler" => {}
            "medium" | "phase" | "volume" => {
                return Err(child.error(format!(
                    "<{}> (participating media) is not supported yet",
                    child.tag
                )))
            }
            other => return Err(child.error(format!("unexpected <{other}> in <scene>"))),
        }
    }
    let integrator = match integrator_node {
        Some(n) => build_integrator(&mut b, n)?,
        None => Integrator::default(),
    };
    let scene_file = root.location.clone();
    let (camera, film, sampler_spec, fov) = match sensor {
        Some(s) => build_sensor(&mut b, s)?,
        None => {
            b.warnings.push(format!(
                "{scene_file}: no sensor; using Mitsuba's default camera"
            ));
            default_sensor()
        }
    };
    let scene = Scene::with_accel(
        b.shapes,
        b.bsdfs,
        b.lights,
        crate::geometry::bvh_wide::BvhWidth::fastest(),
        !options.triangles_only,
    );
    let mut warnings = b.warnings;
    let sampler = build_sampler(&sampler_spec, &film, &mut warnings).map_err(|e| root.error(e))?;
    Ok(LoadedScene {
        scene,
        camera,
        fov,
        film,
        sampler_spec,
        sampler,
        integrator,
        warnings,
    })
}

/// Any integrator of [`crate::integrator::INTEGRATOR_NAMES`]; every
/// property named as an option of [`Integrator::set`] is applied.
fn build_integrator(b: &mut Builder, n: &Node) -> Result<Integrator> {
    let mut it =
        Integrator::with_name(&n.plugin, &Integrator::default()).map_err(|e| n.error(e))?;
    for p in &n.props {
        if !OPTION_NAMES.contains(&p.name.as_str()) {
            b.warn_unused(n, OPTION_NAMES);
            break;
        }
    }
    for p in &n.props {
        if !OPTION_NAMES.contains(&p.name.as_str()) {
            continue;
        }
        let text = match &p.value {
            xml::Value::Integer(v) => v.to_string(),
            xml::Value::Float(v) => v.to_string(),
            xml::Value::Boolean(v) => v.to_string(),
            xml::Value::String(v) => v.clone(),
            _ => return Err(p.error(format!("'{}' must be a number, boolean or string", p.name))),
        };
        if let Err(e) = it.set(&p.name, &text) {
            if e.contains("does not apply") {
                b.warnings.push(format!("{}: {e}; ignored", p.location));
            } else {
                return Err(p.error(e));
            }
        }
    }
    it.validate().map_err(|e| n.error(e))?;
    Ok(it)
}

fn default_sensor() -> (Camera, FilmSpec, SamplerSpec, (f32, FovAxis)) {
    let (w, h) = (768u32, 576u32);
    let aspect = w as f32 / h as f32;
    let fov_x = horizontal_fov(focal_length_fov(50.0), FovAxis::Diagonal, aspect);
    (
        Camera {
            to_world: Affine3A::IDENTITY,
            tan_half_fov_x: (0.5 * fov_x).tan(),
            aspect,
            near_clip: 0.01,
            far_clip: 10000.0,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        },
        FilmSpec::new(w, h, Filter::gaussian(0.5)),
        SamplerSpec::new("independent", 4, 0),
        (focal_length_fov(50.0), FovAxis::Diagonal),
    )
}

/// The diagonal field of view (degrees) of a 35 mm film camera with the
/// given focal length (mm), as Mitsuba's `focal_length`.
fn focal_length_fov(f_mm: f32) -> f32 {
    let diagonal = (36.0f32 * 36.0 + 24.0 * 24.0).sqrt();
    (2.0 * (diagonal / (2.0 * f_mm)).atan()).to_degrees()
}

fn build_sensor(
    b: &mut Builder,
    n: &Node,
) -> Result<(Camera, FilmSpec, SamplerSpec, (f32, FovAxis))> {
    let thin = match n.plugin.as_str() {
        "perspective" => false,
        "thinlens" => true,
        other => {
            return Err(n.error(format!(
                "unknown sensor '{other}' (known: perspective, thinlens)"
            )))
        }
    };
    let mut known = vec![
        "fov",
        "fov_axis",
        "focal_length",
        "near_clip",
        "far_clip",
        "to_world",
        "focus_distance",
    ];
    if thin {
        known.push("aperture_radius");
    }
    b.warn_unused(n, &known);

    let mut film = FilmSpec::new(768, 576, Filter::gaussian(0.5));
    let mut sampler = SamplerSpec::new("independent", 4, 0);
    for child in &n.children {
        match child.tag.as_str() {
            "film" => film = build_film(b, child)?,
            "sampler" => {
                b.warn_unused(child, &["sample_count", "seed", "jitter"]);
                let spp = child.int_or("sample_count", 4)?;
                if !(1..=1 << 24).contains(&spp) {
                    return Err(
                        child.prop_error("sample_count", "sample_count must be between 1 and 2^24")
                    );
                }
                let seed = child.int_or("seed", 0)?;
                sampler = SamplerSpec::new(&child.plugin, spp as u32, seed as u64);
                sampler.jitter = child.bool_or("jitter", true)?;
                let probe = FilmSpec::new(1, 1, Filter::Box { radius: 0.5 });
                build_sampler(&sampler, &probe, &mut Vec::new()).map_err(|e| child.error(e))?;
            }
            other => return Err(child.error(format!("unexpected <{other}> in <sensor>"))),
        }
    }
    let aspect = film.width as f32 / film.height as f32;
    let fov_deg = match (n.get_float("fov")?, n.get_string("focal_length")?) {
        (Some(f), _) => f as f32,
        (None, Some(s)) => {
            let mm: f32 = s.trim_end_matches("mm").trim().parse().map_err(|_| {
                n.prop_error(
                    "focal_length",
                    format!("bad focal length '{s}' (expected e.g. \"50mm\")"),
                )
            })?;
            focal_length_fov(mm)
        }
        (None, None) => focal_length_fov(50.0),
    };
    let axis_name = if n.has("fov") {
        n.string_or("fov_axis", "x")?
    } else {
        "diagonal"
    };
    let axis = FovAxis::parse(axis_name).ok_or_else(|| {
        n.prop_error(
            "fov_axis",
            format!("unknown fov_axis '{axis_name}' (x, y, diagonal, smaller, larger)"),
        )
    })?;
    if !(fov_deg > 0.0 && fov_deg < 180.0) {
        return Err(n.prop_error(
            "fov",
            format!("fov must lie in (0, 180) degrees, got {fov_deg}"),
        ));
    }
    let fov_x = horizontal_fov(fov_deg, axis, aspect);
    let near_clip = n.float_or("near_clip", 0.01)? as f32;
    let far_clip = n.float_or("far_clip", 10000.0)? as f32;
    if !(near_clip > 0.0 && far_clip > near_clip) {
        return Err(n.prop_error("near_clip", "need 0 < near_clip < far_clip"));
    }
    let to_world = affine(n, &n.transform_or_identity("to_world")?, "to_world")?;
    let camera = Camera {
        to_world,
        tan_half_fov_x: (0.5 * fov_x).tan(),
        aspect,
        near_clip,
        far_clip,
        aperture_radius: if thin {
            n.float_or("aperture_radius", 0.1)? as f32
        } else {
            0.0
        },
        focus_distance: n.float_or("focus_distance", 1.0)? as f32,
    };
    if thin && !(camera.focus_distance > 0.0) {
        return Err(n.prop_error("focus_distance", "focus_distance must be positive"));
    }
    Ok((camera, film, sampler, (fov_deg, axis)))
}

fn build_film(b: &mut Builder, n: &Node) -> Result<FilmSpec> {
    if n.plugin != "hdrfilm" {
        return Err(n.error(format!("unknown film '{}' (known: hdrfilm)", n.plugin)));
    }
    b.warn_unused(
        n,
        &[
            "width",
            "height",
            "crop_offset_x",
            "crop_offset_y",
            "crop_width",
            "crop_height",
            "pixel_format",
            "component_format",
            "file_format",
            "banner",
            "sample_border",
        ],
    );
    let dim = |name: &str, default: i64| -> Result<u32> {
        let v = n.int_or(name, default)?;
        if !(0..=1 << 16).contains(&v) {
            return Err(n.prop_error(name, format!("{name} must lie in [0, 65536], got {v}")));
        }
        Ok(v as u32)
    };
    let (w, h) = (dim("width", 768)?, dim("height", 576)?);
    if w == 0 || h == 0 {
        return Err(n.error("film width and height must be positive"));
    }
    let (ox, oy) = (dim("crop_offset_x", 0)?, dim("crop_offset_y", 0)?);
    let (cw, ch) = (
        dim("crop_width", (w - ox.min(w)) as i64)?,
        dim("crop_height", (h - oy.min(h)) as i64)?,
    );
    if cw == 0 || ch == 0 || ox + cw > w || oy + ch > h {
        return Err(n.error(format!(
            "crop window {cw}x{ch}+{ox}+{oy} does not fit the {w}x{h} film"
        )));
    }
    let mut filter = Filter::gaussian(0.5);
    for child in &n.children {
        if child.tag != "rfilter" {
            return Err(child.error(format!("unexpected <{}> in <film>", child.tag)));
        }
        let mut params: Vec<(&str, f32)> = Vec::new();
        for key in ["radius", "stddev", "B", "C", "b", "c", "tau", "lobes"] {
            if let Some(v) = child.get_float(key)? {
                params.push((key, v as f32));
            }
        }
        let name = match child.plugin.as_str() {
            // Catmull-Rom is the Mitchell cubic with B = 0, C = 1/2.
            "catmullrom" => {
                params.extend([("b", 0.0), ("c", 0.5)]);
                "mitchell"
            }
            other => other,
        };
        let get = |k: &str| {
            params
                .iter()
                .find(|(n, _)| n.eq_ignore_ascii_case(k))
                .map(|(_, v)| *v)
        };
        filter = if crate::film::filter::FILTER_NAMES.contains(&name) {
            Filter::build(name, get).map_err(|e| child.error(e))?
        } else {
            b.warnings.push(format!(
                "{}: rfilter '{name}' is not implemented; using 'gaussian'",
                child.location
            ));
            Filter::gaussian(0.5)
        };
        if !(filter.radius() > 0.0 && filter.radius() <= 16.0) && filter.name() != "none" {
            return Err(child.error("filter radius must lie in (0, 16]"));
        }
    }
    Ok(FilmSpec {
        width: w,
        height: h,
        crop_offset: (ox, oy),
        crop_size: (cw, ch),
        filter,
        reconstruction: crate::render::Reconstruction::default(),
    })
}

/// Converts a 4×4 matrix to an affine transform, rejecting projective or
/// singular ones.
fn affine(n: &Node, m: &Mat4, name: &str) -> Result<Affine3A> {
    let row3 = m.row(3);
    if (row3 - glam::Vec4::new(0.0, 0.0, 0.0, 1.0))
        .abs()
        .max_element()
        > 1e-6
    {
        return Err(n.prop_error(name, "transform is projective (last row is not 0 0 0 1)"));
    }
    let a = Affine3A::from_mat4(*m);
    let det = a.matrix3.determinant();
    if !det.is_finite() || det.abs() < 1e-30 {
        return Err(n.prop_error(name, "transform is singular"));
    }
    Ok(a)
}

fn build_shape(b: &mut Builder, n: &Child) -> Result<()> {
    let to_world = affine(n, &n.transform_or_identity("to_world")?, "to_world")?;
    let flip_normals = n.bool_or("flip_normals", false)?;
    let mut common = vec!["to_world", "flip_normals", "id"];
    let geometry = match n.plugin.as_str() {
        "obj" | "ply" => {
            common.extend(["filename", "face_normals"]);
            let path = n
                .get_path("filename")?
                .ok_or_else(|| n.error(format!("{} shape needs a 'filename'", n.plugin)))?;
            let loaded = if n.plugin == "obj" {
                mesh::load_obj(&path)
            } else {
                mesh::load_ply(&path)
            };
            // Name the scene's element too: the user must know which shape.
            let mut data = loaded.map_err(|e| n.error(format!("cannot load mesh: {e}")))?;
            if data.indices.is_empty() {
                return Err(Error::input(Location::file(&path), "mesh has no triangles"));
            }
            if n.bool_or("face_normals", false)? {
                data.normals = None;
            } else if data.normals.is_none() {
                data.compute_vertex_normals();
            }
            ShapeGeometry::Mesh(transform_mesh(data, &to_world))
        }
        "rectangle" => ShapeGeometry::Mesh(transform_mesh(rectangle(), &to_world)),
        "cube" => ShapeGeometry::Mesh(transform_mesh(cube(), &to_world)),
        "disk" => ShapeGeometry::Disk(Disk::new(to_world)),
        "sphere" => {
            common.extend(["center", "radius"]);
            let center = n.point_or("center", Vec3::ZERO)?;
            let radius = n.float_or("radius", 1.0)? as f32;
            if !(radius > 0.0 && radius.is_finite()) {
                return Err(n.prop_error("radius", "sphere radius must be positive"));
            }
            // Mitsuba: to_world · translate(center) · scale(radius).
            let m = to_world
                * Affine3A::from_translation(center)
                * Affine3A::from_scale(Vec3::splat(radius));
            let c = m.transform_point3(Vec3::ZERO);
            let axes = [Vec3::X, Vec3::Y, Vec3::Z].map(|a| m.transform_vector3(a).length());
            let r = axes[0];
            if (axes[1] - r).abs() > 1e-4 * r || (axes[2] - r).abs() > 1e-4 * r {
                return Err(n.prop_error("to_world", "a sphere's to_world must scale uniformly"));
            }
            // uv needs object-space directions: the inverse of the
            // rotation (its transpose).
            let rotation = Mat3::from(m.matrix3) * (1.0 / r);
            ShapeGeometry::Sphere(Sphere {
                center: c,
                radius: r,
                to_object: Affine3A::from_mat3(rotation.transpose()),
            })
        }
        "serialized" => {
            common.extend(["filename", "face_normals", "shape_index"]);
            let path = n
                .get_path("filename")?
                .ok_or_else(|| n.error("serialized shape needs a 'filename'"))?;
            let index = n.int_or("shape_index", 0)?;
            if index < 0 {
                return Err(n.prop_error(
                    "shape_index",
                    format!("shape_index must be non-negative, got {index}"),
                ));
            }
            let (mut data, file_face_normals) = serialized::load_serialized(&path, index as usize)
                .map_err(|e| {
                    let prop = if e.to_string().contains("shape_index") {
                        "shape_index"
                    } else {
                        "filename"
                    };
                    n.prop_error(prop, format!("cannot load serialized mesh: {e}"))
                })?;
            if n.bool_or("face_normals", false)? || file_face_normals {
                data.normals = None;
            } else if data.normals.is_none() {
                data.compute_vertex_normals();
            }
            ShapeGeometry::Mesh(transform_mesh(data, &to_world))
        }
        other => {
            return Err(n.error(format!(
            "unknown shape '{other}' (known: obj, ply, serialized, rectangle, cube, disk, sphere)"
        )))
        }
    };
    b.warn_unused(n, &common);

    let mut bsdf = None;
    let mut emitter = None;
    for child in &n.children {
        match child.tag.as_str() {
            "bsdf" => {
                if bsdf.is_some() {
                    return Err(child.error("a shape can have only one BSDF"));
                }
                bsdf = Some(build_bsdf(b, child)?);
            }
            "emitter" => {
                if emitter.is_some() {
                    return Err(child.error("a shape can have only one emitter"));
                }
                emitter = Some(child);
            }
            other => return Err(child.error(format!("unexpected <{other}> in <shape>"))),
        }
    }
    let bsdf = match bsdf {
        Some(i) => i,
        None => *b.default_bsdf.get_or_insert_with(|| {
            b.bsdfs.push(Arc::new(Diffuse::new(Vec3::splat(0.5))));
            b.bsdfs.len() as u32 - 1
        }),
    };
    let shape_index = b.shapes.len() as u32;
    let mut shape = Shape {
        geometry,
        flip_normals,
        bsdf,
        light: None,
        name: n.id.clone().unwrap_or_else(|| n.plugin.clone()),
    };
    if let Some(e) = emitter {
        if e.plugin != "area" {
            return Err(e.error(format!(
                "a shape's emitter must be 'area', not '{}'",
                e.plugin
            )));
        }
        b.warn_unused(e, &["radiance"]);
        let radiance = emission(e, "radiance", Vec3::ONE)?;
        let area = shape.area();
        if !(area > 0.0 && area.is_finite()) {
            return Err(e.error(format!(
                "area emitter on shape '{}' has zero area",
                shape.name
            )));
        }
        shape.light = Some(b.lights.len() as u32);
        b.lights.push(Box::new(AreaLight {
            shape: shape_index,
            radiance,
        }));
    }
    b.shapes.push(shape);
    Ok(())
}

fn check_colour(n: &Node, name: &str, c: Vec3) -> Result<()> {
    if !c.is_finite() || c.min_element() < 0.0 {
        return Err(n.prop_error(
            name,
            format!("{name} must be finite and non-negative, got {c}"),
        ));
    }
    Ok(())
}

fn build_free_emitter(b: &mut Builder, n: &Node) -> Result<()> {
    match n.plugin.as_str() {
        "point" => {
            b.warn_unused(n, &["intensity", "position", "to_world"]);
            let intensity = emission(n, "intensity", Vec3::ONE)?;
            let position = match n.get_point("position")? {
                Some(p) => p,
                None => affine(n, &n.transform_or_identity("to_world")?, "to_world")?
                    .transform_point3(Vec3::ZERO),
            };
            b.lights.push(Box::new(PointLight {
                position,
                intensity,
            }));
        }
        "constant" => {
            b.warn_unused(n, &["radiance"]);
            let radiance = emission(n, "radiance", Vec3::ONE)?;
            b.lights.push(Box::new(ConstantEnvironment { radiance }));
        }
        "spot" => {
            b.warn_unused(n, &["intensity", "cutoff_angle", "beam_width", "to_world"]);
            if n.child("texture").is_some() || n.has("texture") {
                return Err(n.error("spot: a projected 'texture' is not supported yet"));
            }
            let intensity = emission(n, "intensity", Vec3::ONE)?;
            let cutoff = n.float_or("cutoff_angle", 20.0)? as f32;
            if !(cutoff > 0.0 && cutoff <= 180.0) {
                return Err(n.prop_error(
                    "cutoff_angle",
                    format!("spot: cutoff_angle must lie in (0, 180] degrees, got {cutoff}"),
                ));
            }
            let beam = n.float_or("beam_width", 0.75 * cutoff as f64)? as f32;
            if !(beam > 0.0 && beam <= cutoff) {
                return Err(n.prop_error(
                    "beam_width",
                    format!(
                        "spot: beam_width must lie in (0, cutoff_angle = {cutoff}] degrees, got {beam}"
                    ),
                ));
            }
            let to_world = affine(n, &n.transform_or_identity("to_world")?, "to_world")?;
            b.lights
                .push(Box::new(SpotLight::new(to_world, intensity, cutoff, beam)));
        }
        "directional" => {
            b.warn_unused(n, &["irradiance", "direction", "to_world"]);
            let irradiance = emission(n, "irradiance", Vec3::ONE)?;
            let direction = match n.get_vector("direction")? {
                Some(d) => {
                    if n.has("to_world") {
                        return Err(n.prop_error(
                            "direction",
                            "directional: give either 'direction' or 'to_world', not both",
                        ));
                    }
                    d
                }
                None => affine(n, &n.transform_or_identity("to_world")?, "to_world")?
                    .transform_vector3(Vec3::Z),
            };
            if !(direction.length() > 0.0) || !direction.is_finite() {
                return Err(n.prop_error("direction", "directional: the direction is zero"));
            }
            b.lights
                .push(Box::new(DirectionalLight::new(direction, irradiance)));
        }
        "envmap" => {
            b.warn_unused(n, &["filename", "scale", "to_world", "mis_compensation"]);
            if n.bool_or("mis_compensation", false)? {
                b.warnings.push(format!(
                    "{}: envmap 'mis_compensation' is not implemented; ignored",
                    n.location
                ));
            }
            let path = n
                .get_path("filename")?
                .ok_or_else(|| n.error("envmap needs a 'filename'"))?;
            let image = image_io::read_rgb(&path)
                .map_err(|e| n.prop_error("filename", format!("envmap: cannot load image: {e}")))?;
            if image.width < 2 || image.height < 3 {
                return Err(n.prop_error(
                    "filename",
                    format!(
                        "envmap: the image must be at least 2x3 pixels, got {}x{}",
                        image.width, image.height
                    ),
                ));
            }
            if image.pixels.iter().flatten().any(|v| !v.is_finite()) {
                return Err(
                    n.prop_error("filename", "envmap: the image has NaN or infinite values")
                );
            }
            let scale = n.float_or("scale", 1.0)? as f32;
            if !(scale >= 0.0 && scale.is_finite()) {
                return Err(n.prop_error("scale", "envmap: scale must be finite and non-negative"));
            }
            let to_world = affine(n, &n.transform_or_identity("to_world")?, "to_world")?;
            let rotation = rotation_part(n, &to_world)?;
            b.lights.push(Box::new(EnvironmentMap::new(
                image.width,
                image.height,
                image.pixels,
                scale,
                rotation,
            )));
        }
        "area" => return Err(n.error("an area emitter must be nested in a <shape>")),
        other => {
            return Err(n.error(format!(
            "unknown emitter '{other}' (known: area, point, spot, directional, constant, envmap)"
        )))
        }
    }
    Ok(())
}

/// The rotation of a transform with no shear or non-uniform scale (a
/// uniform scale is divided out; translation is dropped).
fn rotation_part(n: &Node, m: &Affine3A) -> Result<Affine3A> {
    let m3 = Mat3::from(m.matrix3);
    let det = m3.determinant();
    let s = det.abs().cbrt();
    let r = m3 * (1.0 / s);
    let err = (r.transpose() * r - Mat3::IDENTITY).to_cols_array();
    if det < 0.0 || err.iter().any(|e| e.abs() > 1e-3) {
        return Err(n.prop_error(
            "to_world",
            "an environment's to_world must be a rotation (no mirroring, shear or non-uniform scale)",
        ));
    }
    Ok(Affine3A::from_mat3(r))
}

/// How a parameter's `<spectrum>` becomes RGB: Mitsuba's rules (see
/// [`SpectrumUse`]).
fn spectrum_use(name: &str) -> SpectrumUse {
    match name {
        "eta" | "k" | "int_ior" | "ext_ior" => SpectrumUse::Unbounded,
        _ => SpectrumUse::Reflectance,
    }
}

/// A colour property: `<rgb>` (one or three values), a float, or a
/// `<spectrum>` (constant, `wavelength:value` list or file), converted as
/// `usage` says. None when absent.
fn colour_prop(n: &Node, name: &str, usage: SpectrumUse) -> Result<Option<Vec3>> {
    let c = match n.prop(name).map(|p| &p.value) {
        None => return Ok(None),
        Some(xml::Value::Spectrum(xml::Spectrum::Sampled(pairs))) => spectrum_to_rgb(pairs, usage),
        Some(xml::Value::Spectrum(xml::Spectrum::File(path))) => {
            let pairs = read_spectrum_file(path)
                .map_err(|e| n.prop_error(name, format!("bad spectrum file: {e}")))?;
            spectrum_to_rgb(&pairs, usage)
        }
        Some(_) => n.rgb_or(name, Vec3::ZERO)?,
    };
    check_colour(n, name, c)?;
    Ok(Some(c))
}

/// An emitted quantity (radiance, intensity, irradiance).
fn emission(n: &Node, name: &str, default: Vec3) -> Result<Vec3> {
    if let Some(c) = n.child(name) {
        return Err(c.error(format!(
            "a texture ('{}') is not supported for '{name}' of an emitter yet",
            c.plugin
        )));
    }
    Ok(colour_prop(n, name, SpectrumUse::Emission)?.unwrap_or(default))
}

/// Named indices of refraction (Mitsuba 3's table, `ior.h`; complete as
/// of Mitsuba 3.9.1), matched case-insensitively as Mitsuba does.
pub fn named_ior(name: &str) -> Option<f32> {
    Some(match name.to_ascii_lowercase().as_str() {
        "vacuum" => 1.0,
        "helium" => 1.000036,
        "hydrogen" => 1.000132,
        "air" => 1.000277,
        "carbon dioxide" => 1.00045,
        "water" => 1.3330,
        "acetone" => 1.36,
        "ethanol" => 1.361,
        "carbon tetrachloride" => 1.461,
        "glycerol" => 1.4729,
        "benzene" => 1.501,
        "silicone oil" => 1.52045,
        "bromine" => 1.661,
        "water ice" => 1.31,
        "fused quartz" => 1.458,
        "pyrex" => 1.470,
        "acrylic glass" => 1.49,
        "polypropylene" => 1.49,
        "bk7" => 1.5046,
        "sodium chloride" => 1.544,
        "amber" => 1.55,
        "pet" => 1.5750,
        "diamond" => 2.419,
        _ => return None,
    })
}

fn ior(n: &Node, name: &str, default: f32) -> Result<f32> {
    let v = match n.prop(name).map(|p| &p.value) {
        None => default,
        Some(xml::Value::String(s)) => {
            named_ior(s).ok_or_else(|| n.prop_error(name, format!("unknown IOR name '{s}'")))?
        }
        Some(_) => n.float_or(name, default as f64)? as f32,
    };
    if !(v > 0.0 && v.is_finite()) {
        return Err(n.prop_error(name, format!("{name} must be positive")));
    }
    Ok(v)
}

/// A texture-valued parameter: a nested `<texture>` or a `<ref>` to one,
/// or an `rgb`/`spectrum`/float property (constant texture).
fn texture_param(b: &mut Builder, n: &Node, name: &str, default: Vec3) -> Result<Texture> {
    if let Some(c) = n.child(name) {
        return match c.tag.as_str() {
            "texture" => build_texture(b, c),
            other => Err(c.error(format!(
                "'{name}' must be a texture or a colour, not a <{other}>"
            ))),
        };
    }
    Ok(Texture::Constant(
        colour_prop(n, name, spectrum_use(name))?.unwrap_or(default),
    ))
}

fn colour_param(n: &Node, name: &str, default: Vec3) -> Result<Vec3> {
    if let Some(c) = n.child(name) {
        return Err(c.error(format!(
            "a texture ('{}') is not allowed for '{name}' here",
            c.plugin
        )));
    }
    Ok(colour_prop(n, name, spectrum_use(name))?.unwrap_or(default))
}

/// A `<texture>` (`bitmap`, `checkerboard`), built once per node.
fn build_texture(b: &mut Builder, n: &Child) -> Result<Texture> {
    let key = Arc::as_ptr(&n.node);
    if let Some(t) = b.texture_cache.get(&key) {
        return Ok(t.clone());
    }
    let to_uv = UvTransform::from_mat4(&n.transform_or_identity("to_uv")?);
    let t = match n.plugin.as_str() {
        "bitmap" => {
            b.warn_unused(
                n,
                &[
                    "filename",
                    "filter_type",
                    "wrap_mode",
                    "raw",
                    "to_uv",
                    "format",
                ],
            );
            let path = n
                .get_path("filename")?
                .ok_or_else(|| n.error("bitmap texture needs a 'filename'"))?;
            let filter_name = n.string_or("filter_type", "bilinear")?;
            let filter = FilterType::parse(filter_name).ok_or_else(|| {
                n.prop_error(
                    "filter_type",
                    format!("unknown filter_type '{filter_name}' (bilinear, nearest)"),
                )
            })?;
            let wrap_name = n.string_or("wrap_mode", "repeat")?;
            let wrap = WrapMode::parse(wrap_name).ok_or_else(|| {
                n.prop_error(
                    "wrap_mode",
                    format!("unknown wrap_mode '{wrap_name}' (repeat, mirror, clamp)"),
                )
            })?;
            let raw = n.bool_or("raw", false)?;
            let is_png = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("png"));
            let image = if raw && is_png {
                image_io::read_png_encoded(&path)
            } else {
                image_io::read_rgb(&path)
            }
            .map_err(|e| n.prop_error("filename", format!("bitmap: cannot load image: {e}")))?;
            if image.pixels.iter().flatten().any(|v| !v.is_finite()) {
                return Err(
                    n.prop_error("filename", "bitmap: the image has NaN or infinite values")
                );
            }
            Texture::Bitmap(Arc::new(BitmapTexture::new(
                image.width,
                image.height,
                image.pixels,
                filter,
                wrap,
                to_uv,
            )))
        }
        "checkerboard" => {
            b.warn_unused(n, &["color0", "color1", "to_uv"]);
            Texture::Checkerboard(Checkerboard {
                color0: colour_param(n, "color0", Vec3::splat(0.4))?,
                color1: colour_param(n, "color1", Vec3::splat(0.2))?,
                to_uv,
            })
        }
        other => {
            return Err(n.error(format!(
                "unknown texture '{other}' (known: bitmap, checkerboard)"
            )))
        }
    };
    b.texture_cache.insert(key, t.clone());
    Ok(t)
}

fn build_bsdf(b: &mut Builder, n: &Child) -> Result<u32> {
    let key = Arc::as_ptr(&n.node);
    if let Some(&i) = b.bsdf_cache.get(&key) {
        return Ok(i);
    }
    let bsdf = build_bsdf_object(b, n)?;
    b.bsdfs.push(bsdf);
    let i = b.bsdfs.len() as u32 - 1;
    b.bsdf_cache.insert(key, i);
    Ok(i)
}

fn build_bsdf_object(b: &mut Builder, n: &Node) -> Result<Arc<dyn Bsdf>> {
    Ok(match n.plugin.as_str() {
        "diffuse" => {
            b.warn_unused(n, &["reflectance"]);
            let reflectance = texture_param(b, n, "reflectance", Vec3::splat(0.5))?;
            Arc::new(Diffuse::new(reflectance))
        }
        "conductor" => {
            b.warn_unused(n, &["specular_reflectance", "material", "eta", "k"]);
            let (eta, k) = conductor_eta_k(b, n)?;
            let specular = texture_param(b, n, "specular_reflectance", Vec3::ONE)?;
            Arc::new(SmoothConductor::new(eta, k, specular))
        }
        "roughconductor" => {
            b.warn_unused(
                n,
                &[
                    "specular_reflectance",
                    "material",
                    "eta",
                    "k",
                    "distribution",
                    "alpha",
                    "alpha_u",
                    "alpha_v",
                    "sample_visible",
                ],
            );
            let (eta, k) = conductor_eta_k(b, n)?;
            let (alpha_u, alpha_v) = alpha_params(b, n)?;
            Arc::new(RoughConductor {
                distribution: distribution_param(n)?,
                alpha_u,
                alpha_v,
                sample_visible: n.bool_or("sample_visible", true)?,
                eta,
                k,
                specular_reflectance: texture_param(b, n, "specular_reflectance", Vec3::ONE)?,
            })
        }
        "roughdielectric" => {
            b.warn_unused(
                n,
                &[
                    "int_ior",
                    "ext_ior",
                    "specular_reflectance",
                    "specular_transmittance",
                    "distribution",
                    "alpha",
                    "alpha_u",
                    "alpha_v",
                    "sample_visible",
                ],
            );
            let (alpha_u, alpha_v) = alpha_params(b, n)?;
            Arc::new(RoughDielectric {
                distribution: distribution_param(n)?,
                alpha_u,
                alpha_v,
                sample_visible: n.bool_or("sample_visible", true)?,
                eta: relative_ior(n, "bk7")?,
                specular_reflectance: texture_param(b, n, "specular_reflectance", Vec3::ONE)?,
                specular_transmittance: texture_param(b, n, "specular_transmittance", Vec3::ONE)?,
            })
        }
        "thindielectric" => {
            b.warn_unused(
                n,
                &[
                    "int_ior",
                    "ext_ior",
                    "specular_reflectance",
                    "specular_transmittance",
                ],
            );
            let mut d = ThinDielectric::new(relative_ior(n, "bk7")?, 1.0);
            d.specular_reflectance = texture_param(b, n, "specular_reflectance", Vec3::ONE)?;
            d.specular_transmittance = texture_param(b, n, "specular_transmittance", Vec3::ONE)?;
            Arc::new(d)
        }
        "plastic" => {
            b.warn_unused(
                n,
                &[
                    "int_ior",
                    "ext_ior",
                    "diffuse_reflectance",
                    "specular_reflectance",
                    "nonlinear",
                ],
            );
            Arc::new(Plastic::with(
                texture_param(b, n, "diffuse_reflectance", Vec3::splat(0.5))?,
                texture_param(b, n, "specular_reflectance", Vec3::ONE)?,
                relative_ior(n, "polypropylene")?,
                n.bool_or("nonlinear", false)?,
            ))
        }
        "roughplastic" => {
            b.warn_unused(
                n,
                &[
                    "int_ior",
                    "ext_ior",
                    "diffuse_reflectance",
                    "specular_reflectance",
                    "nonlinear",
                    "distribution",
                    "alpha",
                    "alpha_u",
                    "alpha_v",
                    "sample_visible",
                ],
            );
            // Mitsuba's roughplastic takes a plain float roughness (its
            // tables are precomputed) and no anisotropy.
            let (au, av) = alpha_params(b, n)?;
            if !(au.is_constant() && av.is_constant()) {
                return Err(n.error("roughplastic needs a constant 'alpha' (no texture)"));
            }
            let (au, av) = (au.mean(), av.mean());
            if au != av {
                return Err(n.error(
                    "roughplastic does not support anisotropic roughness (alpha_u != alpha_v)",
                ));
            }
            let distr = MicrofacetDistribution::new(
                distribution_param(n)?,
                au.x,
                au.x,
                n.bool_or("sample_visible", true)?,
            );
            Arc::new(RoughPlastic::with(
                distr,
                texture_param(b, n, "diffuse_reflectance", Vec3::splat(0.5))?,
                texture_param(b, n, "specular_reflectance", Vec3::ONE)?,
                relative_ior(n, "polypropylene")?,
                n.bool_or("nonlinear", false)?,
            ))
        }
        "dielectric" => {
            b.warn_unused(
                n,
                &[
                    "int_ior",
                    "ext_ior",
                    "specular_reflectance",
                    "specular_transmittance",
                ],
            );
            let mut d =
                SmoothDielectric::new(ior(n, "int_ior", 1.5046)?, ior(n, "ext_ior", 1.000277)?);
            d.specular_reflectance = texture_param(b, n, "specular_reflectance", Vec3::ONE)?;
            d.specular_transmittance = texture_param(b, n, "specular_transmittance", Vec3::ONE)?;
            Arc::new(d)
        }
        "twosided" => {
            let nested: Vec<&Child> = n.children.iter().filter(|c| c.tag == "bsdf").collect();
            if let Some(c) = n.children.iter().find(|c| c.tag != "bsdf") {
                return Err(c.error(format!("unexpected <{}> in twosided", c.tag)));
            }
            let (front, back) = match nested.as_slice() {
                [f] => {
                    let f = build_bsdf(b, f)?;
                    (f, f)
                }
                [f, k] => (build_bsdf(b, f)?, build_bsdf(b, k)?),
                _ => return Err(n.error("twosided needs one or two nested BSDFs")),
            };
            Arc::new(TwoSided {
                front: b.bsdfs[front as usize].clone(),
                back: b.bsdfs[back as usize].clone(),
            })
        }
        other => {
            return Err(n.error(format!(
                "unknown BSDF '{other}' (known: diffuse, conductor, roughconductor, \
                 dielectric, roughdielectric, thindielectric, plastic, roughplastic, twosided)"
            )))
        }
    })
}

/// `eta` and `k` of a conductor: given (defaults 0 and 1: a perfect
/// mirror), or from a named `material` (not both), as Mitsuba.
fn conductor_eta_k(b: &mut Builder, n: &Node) -> Result<(Texture, Texture)> {
    let material = n.string_or("material", "none")?;
    if n.has("eta") || n.child("eta").is_some() || material == "none" {
        if material != "none" {
            return Err(n.prop_error("material", "specify either (eta, k) or material, not both"));
        }
        return Ok((
            texture_param(b, n, "eta", Vec3::ZERO)?,
            texture_param(b, n, "k", Vec3::ONE)?,
        ));
    }
    let (eta, k) = conductor_ior::lookup(material).ok_or_else(|| {
        n.prop_error(
            "material",
            format!(
                "unknown conductor material '{material}' (known: none, {})",
                conductor_ior::NAMES.join(", ")
            ),
        )
    })?;
    Ok((Texture::Constant(eta), Texture::Constant(k)))
}

/// Mitsuba's `distribution`: `beckmann` (default) or `ggx`.
fn distribution_param(n: &Node) -> Result<MicrofacetType> {
    let name = n.string_or("distribution", "beckmann")?;
    MicrofacetType::parse(name).ok_or_else(|| {
        n.prop_error(
            "distribution",
            format!("unknown microfacet distribution '{name}' (known: beckmann, ggx)"),
        )
    })
}

/// The roughness of a microfacet BSDF: `alpha` (default 0.1) or both of
/// `alpha_u` and `alpha_v`; floats or textures, checked non-negative and
/// finite where constant.
fn alpha_params(b: &mut Builder, n: &Node) -> Result<(Texture, Texture)> {
    let given = |name: &str| n.has(name) || n.child(name).is_some();
    let names = if given("alpha_u") || given("alpha_v") {
        if !(given("alpha_u") && given("alpha_v")) {
            return Err(n.error("both 'alpha_u' and 'alpha_v' must be given"));
        }
        if given("alpha") {
            return Err(n.error("give either 'alpha' or 'alpha_u'/'alpha_v', not both"));
        }
        ["alpha_u", "alpha_v"]
    } else {
        ["alpha", "alpha"]
    };
    let mut out = Vec::with_capacity(2);
    for name in names {
        let t = texture_param(b, n, name, Vec3::splat(0.1))?;
        if t.is_constant() {
            let c = t.mean();
            let a = (c.x + c.y + c.z) / 3.0;
            if !(a.is_finite() && a >= 0.0) {
                return Err(n.prop_error(
                    name,
                    format!("{name} must be a finite non-negative roughness, got {a}"),
                ));
            }
            if a == 0.0 {
                b.warnings.push(format!(
                    "{}: {name} = 0 is clamped to 1e-4 (use the smooth BSDF for zero roughness)",
                    n.location
                ));
            }
        }
        out.push(t);
    }
    let v = out.pop().unwrap();
    Ok((out.pop().unwrap(), v))
}

/// `int_ior / ext_ior` (`ext_ior` defaults to air), which must differ.
fn relative_ior(n: &Node, int_default: &str) -> Result<f32> {
    let int_ior = ior(n, "int_ior", named_ior(int_default).expect("known IOR"))?;
    let ext_ior = ior(n, "ext_ior", 1.000277)?;
    if int_ior == ext_ior {
        return Err(n.error(format!(
            "int_ior and ext_ior must differ (both are {int_ior})"
        )));
    }
    Ok(int_ior / ext_ior)
}

/// Mitsuba's `rectangle`: [-1, 1]² in z = 0, normal +z, uv = (x+1)/2, (y+1)/2.
fn rectangle() -> MeshData {
    MeshData {
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        normals: None,
        uvs: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        indices: vec![[0, 1, 2], [2, 3, 0]],
    }
}

/// Mitsuba's `cube`: [-1, 1]³, 6 faces of 2 triangles, outward normals, and
/// Mitsuba's uv layout per face (measured on Mitsuba 3.9.1 by ray hits):
/// each face's (u, v) is an affine function of two of its coordinates.
fn cube() -> MeshData {
    // (normal axis, sign, uv of a point p on the face).
    type UvFn = fn(Vec3) -> Vec2;
    let faces: [(usize, f32, UvFn); 6] = [
        (0, 1.0, |p| Vec2::new(0.5 * (p.y + 1.0), 0.5 * (1.0 - p.z))),
        (0, -1.0, |p| Vec2::new(0.5 * (p.y + 1.0), 0.5 * (p.z + 1.0))),
        (1, 1.0, |p| Vec2::new(0.5 * (1.0 - p.x), 0.5 * (1.0 - p.z))),
        (1, -1.0, |p| Vec2::new(0.5 * (p.z + 1.0), 0.5 * (p.x + 1.0))),
        (2, 1.0, |p| Vec2::new(0.5 * (p.y + 1.0), 0.5 * (p.x + 1.0))),
        (2, -1.0, |p| Vec2::new(0.5 * (1.0 - p.y), 0.5 * (p.x + 1.0))),
    ];
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    let mut indices = Vec::new();
    for (axis, sign, uv) in faces {
        let mut n = Vec3::ZERO;
        n[axis] = sign;
        let mut u = Vec3::ZERO;
        u[(axis + 1) % 3] = 1.0;
        // v = n × u keeps the winding outward: u × v = n.
        let v = n.cross(u);
        let base = positions.len() as u32;
        for (a, bb) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = n + a * u + bb * v;
            positions.push(p);
            uvs.push(uv(p));
        }
        indices.push([base, base + 1, base + 2]);
        indices.push([base + 2, base + 3, base]);
    }
    MeshData {
        positions,
        normals: None,
        uvs: Some(uvs),
        indices,
    }
}

/// Applies `to_world` to a mesh: points by the affine map, normals by its
/// inverse transpose.
fn transform_mesh(data: MeshData, to_world: &Affine3A) -> TriangleMesh {
    let normal_matrix = Mat3::from(to_world.matrix3).inverse().transpose();
    let positions = data
        .positions
        .iter()
        .map(|&p| to_world.transform_point3(p))
        .collect();
    let normals = data.normals.map(|ns| {
        ns.iter()
            .map(|&n| (normal_matrix * n).normalize_or_zero())
            .collect()
    });
    TriangleMesh::new(positions, normals, data.uvs, data.indices)
}

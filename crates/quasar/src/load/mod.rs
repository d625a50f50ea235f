//! Scene loaders: Mitsuba 3 XML ([`xml`] parses, [`mitsuba`] builds), and
//! the meshes it refers to ([`mesh`]: OBJ and PLY).

pub mod mesh;
pub mod mitsuba;
pub mod serialized;
pub mod xml;

pub use mitsuba::{load_scene_file, load_scene_str, LoadOptions, LoadedScene, SamplerSpec};

/// The built-in Cornell box: the same scene as Mitsuba 3's
/// `mitsuba.cornell_box()`, as Mitsuba XML (also `scenes/cornell-box.xml`).
pub const CORNELL_BOX_XML: &str = include_str!("../../../../scenes/cornell-box.xml");

/// Loads the built-in Cornell box.
pub fn load_cornell_box(options: &LoadOptions) -> crate::Result<LoadedScene> {
    load_scene_str(CORNELL_BOX_XML, "builtin:cornell-box.xml".as_ref(), options)
}

//! URDF → a validated slider description. Every conversion from urdf-rs types lives in
//! this folder.
//!
//! The file is read by our own pass over the XML (roxmltree) into urdf-rs's types: urdf-rs
//! does not check that joint parents exist, that link names are unique or that
//! `lower <= upper`, drops unknown elements silently, loses every element under a default
//! namespace, and its serde messages name neither the line nor the element. Our pass checks
//! every element and attribute of URDF's own with its line, so a typo is an error that names
//! the file, the element and its line, and what it skips (other tools' extensions, unknown
//! attributes, elements in the wrong place) is a warning with file and line.
//!
//! # The extension element
//!
//! Quantities URDF has no element for are given in one `<ngpc_testbed>` element under
//! `<robot>` (all optional; the caller's configuration may override them):
//!
//! ```xml
//! <ngpc_testbed>
//!   <cubic_spring joint="slide" f1="100" f3="500000"/>   <!-- N/m, N/m^3 -->
//!   <coulomb_friction level="0.2"/>                      <!-- N, sets mu = level/(m g) -->
//!   <actuator joint="slide" kt="1"/>                     <!-- N per unit of u -->
//! </ngpc_testbed>
//! ```
//!
//! # Layout
//!
//! `xml`, `attributes` and `build` are the pass over the XML; `slider` reads the robot into a
//! [`SliderSpec`] over one link tree (`tree`), with a section per concern: the slide joint
//! (`joint`), the lumped inertia (`inertia`), the shapes and the support (`collision`), what
//! moves with the carriage besides its links and PyBullet's friction (`mimic`); `frame`
//! composes the poses, `context` locates messages, `spec` and `error` hold what comes out.
//! `chain` reads a serial arm into an [`ArmSpec`](crate::plant::ArmSpec) over the same tree,
//! lumping and framing its bodies with `inertia` and `frame`.

mod attributes;
mod build;
mod chain;
mod collision;
mod context;
mod error;
mod frame;
mod inertia;
mod joint;
mod mimic;
mod slider;
mod spec;
mod tree;
mod xml;

use std::path::{Path, PathBuf};

pub use chain::{ArmOptions, MAX_BOX_M, MIN_BOX_M, load_arm, parse_arm};
pub use error::UrdfError;
pub use joint::MAX_EFFORT_N;
pub use slider::{MAX_URDF_BYTES, MAX_XML_DEPTH, SliderOptions, parse_slider_with};
pub use spec::{Geometry, PoseSpec, ShapeSpec, SliderExtension, SliderSpec, Support};

/// Reads and validates `path`, taking the only prismatic joint, or the one named `joint`.
pub fn load_slider(path: &Path, joint: Option<&str>) -> Result<SliderSpec, UrdfError> {
    load_slider_with(
        path,
        &SliderOptions {
            joint,
            ..Default::default()
        },
    )
}

/// The last URDF read: its file, text and options, and what it gave. A sweep reads one URDF
/// for each of its variants, and its parsing is most of a variant's check (1.2 M of 2.15 M
/// instructions, callgrind): the text is still read and compared each time, so an edited file
/// is parsed again.
type LastRead = Option<(
    PathBuf,
    String,
    (Option<String>, Vec<String>, Option<Support>),
    SliderSpec,
)>;
static LAST_READ: std::sync::Mutex<LastRead> = std::sync::Mutex::new(None);

/// Reads and validates `path` with `opts`.
pub fn load_slider_with(path: &Path, opts: &SliderOptions<'_>) -> Result<SliderSpec, UrdfError> {
    let text =
        crate::input::read_text(path, "URDF", MAX_URDF_BYTES).map_err(|e| UrdfError::Io {
            file: path.to_owned(),
            reason: e.reason(),
        })?;
    let key = (
        opts.joint.map(str::to_owned),
        opts.lock.to_vec(),
        opts.support,
    );
    let last = || LAST_READ.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((p, t, k, spec)) = last().as_ref()
        && p == path
        && *t == text
        && *k == key
    {
        return Ok(spec.clone());
    }
    let spec = parse_slider_with(&text, path, opts)?;
    *last() = Some((path.to_owned(), text, key, spec.clone()));
    Ok(spec)
}

/// Validates URDF text; `file` is used in messages.
pub fn parse_slider(text: &str, file: &Path, joint: Option<&str>) -> Result<SliderSpec, UrdfError> {
    parse_slider_with(
        text,
        file,
        &SliderOptions {
            joint,
            ..Default::default()
        },
    )
}

//! The context every section of the conversion reports in: the file, and the lines of the
//! elements its messages name.

use std::collections::HashMap;
use std::path::Path;

use super::error::UrdfError;

/// What every section's messages need: the file, the line of `<robot>` and of each
/// `<link name="…">` and `<joint name="…">` (by that text), and of each link's collisions.
pub(super) struct Context<'a> {
    pub(super) file: &'a Path,
    pub(super) lines: &'a [(String, u32)],
    pub(super) collision_lines: &'a HashMap<String, Vec<u32>>,
}

impl Context<'_> {
    /// The line of the `<joint name=…>` or `<link name=…>` the element string starts with, else
    /// `<robot>`'s.
    pub(super) fn line_of(&self, element: &str) -> u32 {
        let found = self
            .lines
            .iter()
            .find(|(k, _)| element.starts_with(k.as_str()));
        let robot = self.lines.iter().find(|(k, _)| k == "<robot>");
        found.or(robot).map_or(0, |(_, l)| *l)
    }

    /// `file:line` of `element` (as [`Context::line_of`] finds it), for a warning.
    pub(super) fn at(&self, element: &str) -> String {
        format!("{}:{}", self.file.display(), self.line_of(element))
    }

    /// The line of the `i`-th `<collision>` of `link` (the link's where not known).
    pub(super) fn collision_line(&self, link: &str, i: usize) -> u32 {
        self.collision_lines
            .get(link)
            .and_then(|v| v.get(i).copied())
            .unwrap_or_else(|| self.line_of(&format!("<link name=\"{link}\">")))
    }

    /// A structural or value error on `element`, at its line ([`Context::line_of`]).
    pub(super) fn invalid(&self, element: String, problem: String) -> UrdfError {
        UrdfError::Invalid {
            file: self.file.to_owned(),
            line: self.line_of(&element),
            element,
            problem,
        }
    }

    /// A structural or value error on `element` at `line`.
    pub(super) fn invalid_at(&self, line: u32, element: String, problem: String) -> UrdfError {
        UrdfError::Invalid {
            file: self.file.to_owned(),
            line,
            element,
            problem,
        }
    }

    /// What the scenario's `key` asked for does not fit `element`.
    pub(super) fn asked(&self, key: &'static str, element: String, problem: String) -> UrdfError {
        UrdfError::Asked {
            key,
            file: self.file.to_owned(),
            line: self.line_of(&element),
            element,
            problem,
        }
    }
}

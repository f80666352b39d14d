//! The context every section of the conversion reports in: the file, and the lines of the
//! elements its messages name.

use std::path::Path;

use super::error::UrdfError;

/// What every section's messages need: the file, and the line of each `<link name="…">` and
/// `<joint name="…">` (by that text).
pub(super) struct Context<'a> {
    pub(super) file: &'a Path,
    pub(super) lines: &'a [(String, u32)],
}

impl Context<'_> {
    /// A structural or value error on `element`, at the line of the `<joint name=…>` or
    /// `<link name=…>` the element string starts with (none where it starts with neither).
    pub(super) fn invalid(&self, element: String, problem: String) -> UrdfError {
        let line = self
            .lines
            .iter()
            .filter(|(k, _)| element.starts_with(k.as_str()))
            .map(|(_, l)| *l)
            .next()
            .unwrap_or(0);
        UrdfError::Invalid {
            file: self.file.to_owned(),
            line,
            element,
            problem,
        }
    }

    /// A structural or value error on `element`, without a line.
    pub(super) fn unlined(&self, element: String, problem: String) -> UrdfError {
        UrdfError::Invalid {
            file: self.file.to_owned(),
            line: 0,
            element,
            problem,
        }
    }
}

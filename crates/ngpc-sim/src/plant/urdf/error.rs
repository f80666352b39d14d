//! Why a URDF was refused: every variant names the file, and the element and line where known.

use std::path::PathBuf;

/// Why a URDF was refused. Every variant names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read.
    #[error("{file}: cannot read the URDF: {reason}")]
    Io {
        /// File.
        file: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// Not well-formed XML.
    #[error("{file}:{line}: not well-formed XML: {reason}")]
    Xml {
        /// File.
        file: PathBuf,
        /// Line where the parser stopped.
        line: u32,
        /// The parser's message (with line and column).
        reason: String,
    },
    /// An element where it does not belong, or misspelt.
    #[error("{file}:{line}: unknown element <{element}> inside <{parent}>: allowed are {allowed}")]
    UnknownElement {
        /// File.
        file: PathBuf,
        /// Line.
        line: u32,
        /// The element.
        element: String,
        /// Its parent.
        parent: String,
        /// What may stand there.
        allowed: String,
    },
    /// An unknown attribute on an extension element.
    #[error("{file}:{line}: unknown attribute `{attribute}` on <{element}>: allowed are {allowed}")]
    UnknownAttribute {
        /// File.
        file: PathBuf,
        /// Line.
        line: u32,
        /// The element.
        element: String,
        /// The attribute.
        attribute: String,
        /// What is allowed.
        allowed: String,
    },
    /// An attribute of a URDF element is missing or not what URDF allows.
    #[error("{file}:{line}: <{element}> attribute `{attribute}`: {problem}")]
    Attribute {
        /// File.
        file: PathBuf,
        /// Line.
        line: u32,
        /// The element.
        element: String,
        /// The attribute.
        attribute: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
    /// What the caller asked for (`[plant] joint`, `lock` or `support`) does not fit the URDF.
    #[error("{file}:{line}: {element}: {problem}")]
    Asked {
        /// The scenario's key that asked: `joint`, `lock` or `support`.
        key: &'static str,
        /// File.
        file: PathBuf,
        /// Line of the element (the `<robot>`'s where the element does not exist).
        line: u32,
        /// The element.
        element: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
    /// A structural or value check failed.
    #[error("{file}{}: {element}: {problem}", at_line(.line))]
    Invalid {
        /// File.
        file: PathBuf,
        /// Line of the element (0 where the element string says it).
        line: u32,
        /// The element, e.g. `<joint name="slide">/<limit>`.
        element: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
}

impl UrdfError {
    /// The scenario key (`joint`, `lock`, `support`) whose value the error is about, if any.
    pub fn asked_key(&self) -> Option<&'static str> {
        match self {
            UrdfError::Asked { key, .. } => Some(key),
            _ => None,
        }
    }
}

fn at_line(line: &u32) -> String {
    if *line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

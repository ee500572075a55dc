//! The shape every file-reading error of graspbed shares: the file could not be read, its
//! syntax is wrong, a value in it is unusable (with the element or field and, where known,
//! the line), or it uses something graspbed does not support. Each family ([`AssetError`],
//! [`ScenarioError`], [`MetricsFileError`]) is its own type, so callers (and the Python
//! package's exception classes) can tell them apart, but they are written by one macro: the
//! same variants, constructors and messages.
//!
//! [`AssetError`]: crate::asset::AssetError
//! [`ScenarioError`]: crate::testbed::scenario::ScenarioError
//! [`MetricsFileError`]: crate::affordance::metrics_file::MetricsFileError

/// Defines a file-error family `$name` (see the module docs).
macro_rules! file_error {
    ($(#[$meta:meta])* $name:ident) => {
        $(#[$meta])*
        #[derive(Debug, thiserror::Error)]
        pub enum $name {
            /// The file could not be read at all.
            #[error("{}: {source}", path.display())]
            Io {
                /// The file that failed.
                path: std::path::PathBuf,
                /// The underlying I/O error.
                source: std::io::Error,
            },
            /// The file was read but its syntax is wrong (the message carries the line and
            /// column where the parser knows them).
            #[error("{}: {message}", path.display())]
            Parse {
                /// The file that failed.
                path: std::path::PathBuf,
                /// What the parser reported.
                message: String,
            },
            /// The syntax is fine but an element or field holds something graspbed cannot
            /// use.
            #[error("{}{}: {}{message}", path.display(), $crate::error::line_part(*line),
                $crate::error::element_part(element))]
            Invalid {
                /// The file that failed.
                path: std::path::PathBuf,
                /// 1-based line of the value, 0 when unknown.
                line: usize,
                /// The element or field at fault, e.g. `joint 'finger_joint2'` or
                /// ``field `policy` ``; empty when the message says it all.
                element: String,
                /// What is wrong and, where it helps, what to do about it.
                message: String,
            },
            /// The file uses something graspbed deliberately does not support.
            #[error("{}: unsupported: {message}", path.display())]
            Unsupported {
                /// The file that failed.
                path: std::path::PathBuf,
                /// What is unsupported and the way around it.
                message: String,
            },
        }

        impl $name {
            /// An I/O error on `path`.
            pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
                $name::Io {
                    path: path.to_path_buf(),
                    source,
                }
            }

            /// A syntax error in `path`.
            pub fn parse(path: &std::path::Path, message: impl Into<String>) -> Self {
                $name::Parse {
                    path: path.to_path_buf(),
                    message: message.into(),
                }
            }

            /// An unusable `element` of `path` (line unknown).
            pub fn invalid(
                path: &std::path::Path,
                element: impl Into<String>,
                message: impl Into<String>,
            ) -> Self {
                $name::invalid_at(path, 0, element, message)
            }

            /// An unusable `element` of `path` at `line` (1-based; 0 when unknown).
            pub fn invalid_at(
                path: &std::path::Path,
                line: usize,
                element: impl Into<String>,
                message: impl Into<String>,
            ) -> Self {
                $name::Invalid {
                    path: path.to_path_buf(),
                    line,
                    element: element.into(),
                    message: message.into(),
                }
            }

            /// Something in `path` graspbed does not support.
            pub fn unsupported(path: &std::path::Path, message: impl Into<String>) -> Self {
                $name::Unsupported {
                    path: path.to_path_buf(),
                    message: message.into(),
                }
            }

            /// The file the error is about.
            pub fn path(&self) -> &std::path::Path {
                match self {
                    $name::Io { path, .. }
                    | $name::Parse { path, .. }
                    | $name::Invalid { path, .. }
                    | $name::Unsupported { path, .. } => path,
                }
            }
        }
    };
}

pub(crate) use file_error;

/// `:LINE` when the line is known.
#[doc(hidden)]
pub fn line_part(line: usize) -> String {
    if line > 0 {
        format!(":{line}")
    } else {
        String::new()
    }
}

/// `ELEMENT: ` when there is one.
#[doc(hidden)]
pub fn element_part(element: &str) -> String {
    if element.is_empty() {
        String::new()
    } else {
        format!("{element}: ")
    }
}

/// The element name of a scenario or file field: ``field `name` ``.
pub fn field(name: &str) -> String {
    format!("field `{name}`")
}

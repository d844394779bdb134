//! The model interchange file `adhsmm/1` of the ADHSMM toolkit (conventions section 6).
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! Loading validates everything the conventions list and names the offending field
//! (`emissions[3].cov: not positive definite`); saving then loading gives
//! back the same numbers, bit for bit.
//!
//! A task-parameterised model ([`TpFile`], beyond the paper) holds in each
//! emission one Gaussian per task frame, `{"frames": [{"mean", "cov"}, ...]}`
//! ([`FileEmission`]); [`AnyFile`] reads a file of either kind.
//!
//! ```
//! use model_file::AdhsmmFile;
//! let text = r#"{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
//!   "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
//!   "emissions": [{"mean": [0.0], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]}],
//!   "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
//!     {"type": "gmm", "input_dim": 1, "weights": [1.0],
//!      "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]]}]}"#;
//! let file = AdhsmmFile::from_json(text)?;
//! let model = &file.model;
//! assert_eq!((model.num_states(), model.position_dim(), model.input_dim()), (2, 1, 1));
//! assert!(model.is_final(1));
//! assert_eq!(AdhsmmFile::from_json(&file.to_json())?, file);
//! # Ok::<(), model_file::ModelError>(())
//! ```

mod durations;
mod emissions;
mod error;
mod file;
mod read;
mod scan;
mod write;

pub use durations::FileDuration;
pub use emissions::FileEmission;
pub use error::ModelError;
pub use file::{AdhsmmFile, AdhsmmModel, AnyFile, ModelFile, TpFile, TpModel, FORMAT};

//! The crate's error: one variant per stage, each carrying that stage's structured error.

/// Anything that stops a run before its outputs are written: bad input or usage (exit code 2).
/// An outcome of the design (a missed tolerance, parts that cannot be made with the job's
/// settings) is not an error: the outputs are written, marked, and the run exits 1.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Job file problem.
    #[error(transparent)]
    Job(#[from] crate::job::JobError),
    /// Mesh file problem.
    #[error(transparent)]
    Input(#[from] crate::input::InputError),
    /// Bad surface parameters.
    #[error("surface: {0}")]
    Surface(#[from] crate::surfaces::SurfaceError),
    /// The initial model could not be built.
    #[error("model: {0}")]
    Model(String),
    /// The solver failed.
    #[error("solver: {0}")]
    Solver(#[from] crate::solver::SolverError),
    /// Panels could not be made or nested.
    #[error("fabrication: {0}")]
    Fabrication(#[from] crate::fabricate::FabricationError),
    /// The output folder cannot be claimed or swapped in.
    #[error(transparent)]
    OutputFolder(#[from] crate::export::stage::OutputError),
    /// Outputs could not be written.
    #[error("{path}: cannot write output: {source}")]
    Output {
        /// File or folder being written.
        path: std::path::PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
}

//! The crate's error: one variant per stage, each carrying that stage's structured error.

/// Anything that stops a run before its outputs are written. All but `Unfabricable` are bad
/// input or usage (exit code 2); a run that only misses tolerances is not an error.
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
    /// The optimisation's result cannot be fabricated (a panel folded, a beam that cannot be
    /// cut): an outcome of the run, not bad input, so the CLI exits 1 like a missed tolerance.
    #[error("result: {0}")]
    Unfabricable(String),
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

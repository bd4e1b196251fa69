//! Sparse symmetric positive-definite solves with a symbolic factorisation computed once.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{MatMut, Side};

/// Lower-triangular CSC pattern plus its symbolic Cholesky (fill-reducing ordering inside),
/// so that every iteration only refactors numerically.
pub struct SpdSolver {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLlt<usize>,
    numeric: Option<Llt<usize, f64>>,
}

impl SpdSolver {
    /// Builds the pattern from per-column sorted row indices (each `>=` its column).
    pub fn new(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Result<Self, String> {
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = SymbolicLlt::try_new(pattern.as_ref(), Side::Lower).map_err(|e| format!("{e:?}"))?;
        Ok(SpdSolver { pattern, symbolic, numeric: None })
    }

    /// Number of stored entries (length of the value array `factor` expects).
    pub fn nnz(&self) -> usize {
        self.pattern.row_idx().len()
    }

    /// Numeric factorisation of the matrix with the stored pattern and these values.
    pub fn factor(&mut self, values: &[f64]) -> Result<(), String> {
        let mat = SparseColMatRef::new(self.pattern.as_ref(), values);
        self.numeric = None;
        let llt = Llt::try_new_with_symbolic(self.symbolic.clone(), mat, Side::Lower).map_err(|e| format!("{e:?}"))?;
        self.numeric = Some(llt);
        Ok(())
    }

    /// Solves in place with the last factorisation; `false` when there is none.
    pub fn solve(&self, rhs: &mut [f64]) -> bool {
        let Some(llt) = &self.numeric else { return false };
        let n = rhs.len();
        llt.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, 1));
        true
    }
}

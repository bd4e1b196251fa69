//! Sparse symmetric positive-definite solves with a symbolic factorisation computed once.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

/// Lower-triangular CSC pattern plus its symbolic Cholesky, so that every iteration only
/// refactors numerically; factor values and workspace are allocated once.
pub struct SpdSolver {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    factor: Vec<f64>,
    scratch: MemBuffer,
    factored: bool,
}

fn par() -> Par {
    faer::get_global_parallelism()
}

impl SpdSolver {
    /// Builds the pattern from per-column sorted row indices (each `>=` its column), with
    /// faer's approximate-minimum-degree ordering.
    pub fn new(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Result<Self, String> {
        Self::with_ordering(n, col_ptr, row_idx, None)
    }

    /// As [`new`](Self::new), but when the unknowns come in blocks of `block` (vertex
    /// coordinates) the ordering is computed on the block graph `(bcol_ptr, brow_idx)` and
    /// expanded, which keeps each block contiguous (dense supernodes) and is cheaper to order.
    pub fn with_ordering(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        blocks: Option<(usize, &[usize], &[usize])>,
    ) -> Result<Self, String> {
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = match blocks {
            Some((b, bcol_ptr, brow_idx))
                if b > 0 && n.is_multiple_of(b) && bcol_ptr.len() == n / b + 1 =>
            {
                let nb = n / b;
                let bpat = SymbolicSparseColMat::new_checked(
                    nb,
                    nb,
                    bcol_ptr.to_vec(),
                    None,
                    brow_idx.to_vec(),
                );
                let mut bp = vec![0usize; nb];
                let mut bpi = vec![0usize; nb];
                let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(nb, brow_idx.len()))
                    .map_err(|e| format!("{e:?}"))?;
                amd::order(
                    &mut bp,
                    &mut bpi,
                    bpat.as_ref(),
                    Default::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| format!("{e:?}"))?;
                let mut perm = vec![0usize; n];
                let mut inv = vec![0usize; n];
                for k in 0..nb {
                    for a in 0..b {
                        perm[b * k + a] = b * bp[k] + a;
                    }
                }
                for (i, &p) in perm.iter().enumerate() {
                    inv[p] = i;
                }
                let pr = PermRef::new_checked(&perm, &inv, n);
                factorize_symbolic_cholesky(
                    pattern.as_ref(),
                    Side::Lower,
                    SymmetricOrdering::Custom(pr),
                    Default::default(),
                )
            }
            _ => factorize_symbolic_cholesky(
                pattern.as_ref(),
                Side::Lower,
                SymmetricOrdering::Amd,
                Default::default(),
            ),
        }
        .map_err(|e| format!("{e:?}"))?;
        let factor = vec![0.0; symbolic.len_val()];
        let req = symbolic
            .factorize_numeric_llt_scratch::<f64>(par(), Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, par()));
        let scratch = MemBuffer::try_new(req).map_err(|e| format!("{e:?}"))?;
        Ok(SpdSolver {
            pattern,
            symbolic,
            factor,
            scratch,
            factored: false,
        })
    }

    /// Number of stored entries (length of the value array `factor` expects).
    pub fn nnz(&self) -> usize {
        self.pattern.row_idx().len()
    }

    /// Number of stored entries of the Cholesky factor (fill-in included).
    pub fn factor_nnz(&self) -> usize {
        self.factor.len()
    }

    /// Numeric factorisation of the matrix with the stored pattern and these values.
    pub fn factor(&mut self, values: &[f64]) -> Result<(), String> {
        self.factored = false;
        let mat = SparseColMatRef::new(self.pattern.as_ref(), values);
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.factor,
                mat,
                Side::Lower,
                LltRegularization::default(),
                par(),
                MemStack::new(&mut self.scratch),
                Default::default(),
            )
            .map_err(|e| format!("{e:?}"))?;
        self.factored = true;
        Ok(())
    }

    /// Solves in place with the last factorisation; `false` when there is none.
    pub fn solve(&mut self, rhs: &mut [f64]) -> bool {
        if !self.factored {
            return false;
        }
        let n = rhs.len();
        LltRef::new(&self.symbolic, &self.factor).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            par(),
            MemStack::new(&mut self.scratch),
        );
        true
    }
}

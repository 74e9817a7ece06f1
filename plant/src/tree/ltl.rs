//! Featherstone's LTL factorization of a tree's mass matrix and its two triangular solves
//! (RBDA, section 6.5): `H = L' L` with `L` lower triangular and the sparsity of the tree, no
//! fill-in. Each loop visits a degree of freedom's ancestors, nearest first, from a list made
//! once ([`Ancestors`]) rather than by walking the parent links every time.

/// No parent (the parent of a root degree of freedom).
pub(super) const NONE: usize = usize::MAX;

/// The ancestors of every degree of freedom of a tree, nearest first, in one flat list.
#[derive(Clone, Debug)]
pub(super) struct Ancestors {
    /// `list[start[k]..start[k + 1]]` are the ancestors of `k`.
    start: Vec<usize>,
    list: Vec<usize>,
}

impl Ancestors {
    /// The ancestors of a tree given by `parent[k] < k`, the degree of freedom that `k` hangs
    /// from (`NONE` for a root).
    pub(super) fn of_parents(parent: &[usize]) -> Ancestors {
        let mut start = Vec::with_capacity(parent.len() + 1);
        let mut list = Vec::new();
        for &p in parent {
            start.push(list.len());
            let mut i = p;
            while i != NONE {
                list.push(i);
                i = parent[i];
            }
        }
        start.push(list.len());
        Ancestors { start, list }
    }

    /// The ancestors of `k`, nearest first.
    pub(super) fn of(&self, k: usize) -> &[usize] {
        &self.list[self.start[k]..self.start[k + 1]]
    }

    /// The number of degrees of freedom.
    pub(super) fn len(&self) -> usize {
        self.start.len() - 1
    }
}

/// Factorizes `H = L' L` in place (RBDA, table 6.3). Reads only the entries of the `n x n`
/// matrix `h` between a degree of freedom and its ancestors; returns false if `H` is not
/// positive definite.
pub(super) fn ltl_factor(h: &mut [f64], anc: &Ancestors) -> bool {
    let n = anc.len();
    for k in (0..n).rev() {
        let d = h[k * n + k];
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let a = d.sqrt();
        // Row k, and the rows above it (its ancestors' rows among them).
        let (upper, rest) = h.split_at_mut(k * n);
        let row_k = &mut rest[..n];
        row_k[k] = a;
        let above = anc.of(k);
        for &i in above {
            row_k[i] /= a;
        }
        for (m, &i) in above.iter().enumerate() {
            let hki = row_k[i];
            let row_i = &mut upper[i * n..(i + 1) * n];
            // `i` itself, then its ancestors: the entries `above[m..]` of row `k`.
            for &j in &above[m..] {
                row_i[j] -= hki * row_k[j];
            }
        }
    }
    true
}

/// Solves `L' z = b` in place (`x` holds `b` and becomes `z`).
pub(super) fn ltl_solve_lt(l: &[f64], anc: &Ancestors, x: &mut [f64]) {
    let n = anc.len();
    for k in (0..n).rev() {
        // A zero stays the same zero (`L` has a positive diagonal): no division.
        if x[k] == 0.0 {
            continue;
        }
        x[k] /= l[k * n + k];
        let xk = x[k];
        if xk != 0.0 {
            for &i in anc.of(k) {
                x[i] -= l[k * n + i] * xk;
            }
        }
    }
}

/// Solves `L x = y` in place (`x` holds `y` and becomes `x`).
pub(super) fn ltl_solve_l(l: &[f64], anc: &Ancestors, x: &mut [f64]) {
    let n = anc.len();
    for k in 0..n {
        let mut s = x[k];
        for &i in anc.of(k) {
            s -= l[k * n + i] * x[i];
        }
        x[k] = s / l[k * n + k];
    }
}

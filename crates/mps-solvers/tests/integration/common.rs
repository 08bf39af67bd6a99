//! Test matrices and a dense reference for the linear-solver tests, and the plainest step.
#![allow(dead_code)]

use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_solvers::linear::{
    assemble, CsrBuilder, CsrMatrix, Jacobi, Pcg, SolverSettings, UnknownMap,
};
use mps_solvers::{
    NoViscosity, NumberDensitySource, SemiImplicitStep, StaticWalls, StepConfig, StepError,
};
use nalgebra::{DMatrix, DVector};

/// The 2-D step of [`plain_step`].
pub type PlainStep = SemiImplicitStep<
    2,
    InverseDistance,
    NoViscosity,
    NumberDensitySource,
    MinimumValue<StandardGradient>,
    Pcg<Jacobi>,
    StaticWalls,
>;

/// The 2-D step of `config` with the plainest parts: inverse-distance weight, no viscosity, the
/// default number-density source, the minimum-value pressure gradient, Jacobi-PCG with default
/// settings and static walls.
pub fn plain_step(config: StepConfig<2>) -> Result<PlainStep, StepError> {
    SemiImplicitStep::new(
        config,
        InverseDistance,
        NoViscosity,
        NumberDensitySource::default(),
        MinimumValue(StandardGradient),
        Pcg::jacobi(SolverSettings::default()),
        StaticWalls,
    )
}

/// SplitMix64: small deterministic generator for seeded test matrices.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    pub fn index(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    pub fn vector(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.range(-1.0, 1.0)).collect()
    }
}

/// Random sparse SPD matrix: symmetric pattern with about `per_row` off-diagonals per row, values of
/// both signs, diagonal `sum_j |a_ij| + U(0.05, 1)` (strictly diagonally dominant, hence SPD).
pub fn random_spd(n: usize, per_row: usize, seed: u64) -> CsrMatrix {
    let mut rng = Rng::new(seed);
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for i in 0..n {
        for _ in 0..per_row / 2 {
            let j = rng.index(n);
            if j == i {
                continue;
            }
            let v = rng.range(-1.0, 1.0);
            rows[i].push((j, v));
            rows[j].push((i, v));
        }
    }
    let mut b = CsrBuilder::new(n);
    for r in &rows {
        // Duplicated (i, j) pairs are summed by the builder, symmetric on both sides.
        let mut sums = std::collections::BTreeMap::new();
        for &(j, v) in r {
            *sums.entry(j).or_insert(0.0) += v;
        }
        let off: f64 = sums.values().map(|v: &f64| v.abs()).sum();
        b.push_row(off + rng.range(0.05, 1.0), r.iter().copied())
            .expect("row");
    }
    b.finish().expect("matrix")
}

/// Grid Laplacian (5-point in 2-D, 7-point in 3-D) on the nodes `0..=m+1` in each direction; the
/// boundary layer is Dirichlet with the value `g(node)`; the interior `m^d` nodes are unknown.
/// Returns the particle count, the map, the row function's data (neighbour lists) and the known
/// field.
pub struct Grid {
    pub dims: Vec<usize>,
    pub known: Vec<f64>,
    pub map: UnknownMap,
}

impl Grid {
    pub fn new(d: usize, m: usize) -> Self {
        let dims = vec![m + 2; d];
        let n: usize = dims.iter().product();
        let grid = Self {
            dims,
            known: Vec::new(),
            map: UnknownMap::all(0).expect("map"),
        };
        let map = UnknownMap::from_fn(n, |p| grid.coords(p).iter().all(|c| (1..=m).contains(c)))
            .expect("map");
        let known = (0..n)
            .map(|p| {
                let c = grid.coords(p);
                c.iter()
                    .enumerate()
                    .map(|(k, &x)| ((k + 1) as f64 * 0.3 * x as f64).sin())
                    .sum::<f64>()
            })
            .collect();
        Self {
            dims: grid.dims,
            known,
            map,
        }
    }

    pub fn n_particles(&self) -> usize {
        self.dims.iter().product()
    }

    pub fn coords(&self, mut p: usize) -> Vec<usize> {
        let mut c = Vec::with_capacity(self.dims.len());
        for &d in &self.dims {
            c.push(p % d);
            p /= d;
        }
        c
    }

    pub fn index(&self, c: &[usize]) -> usize {
        let mut p = 0;
        for k in (0..self.dims.len()).rev() {
            p = p * self.dims[k] + c[k];
        }
        p
    }

    /// Stencil of particle `p`: `(2d, [(neighbour, -1)])`.
    pub fn row(&self, p: usize) -> (f64, Vec<(usize, f64)>) {
        let c = self.coords(p);
        let mut e = Vec::new();
        for k in 0..self.dims.len() {
            for s in [-1i64, 1] {
                let ck = c[k] as i64 + s;
                if ck >= 0 && (ck as usize) < self.dims[k] {
                    let mut cc = c.clone();
                    cc[k] = ck as usize;
                    e.push((self.index(&cc), -1.0));
                }
            }
        }
        (2.0 * self.dims.len() as f64, e)
    }

    /// Assembled reduced system and Dirichlet right-hand side plus a unit source.
    pub fn system(&self) -> (CsrMatrix, Vec<f64>) {
        let (a, mut rhs) = assemble(self.n_particles(), &self.map, |p| self.row(p), &self.known)
            .expect("assemble");
        for r in rhs.iter_mut() {
            *r += 1.0;
        }
        (a, rhs)
    }
}

/// MPS-like 3-D Laplacian: particles on a cubic lattice of `(m+2*layers)^3` sites, weight
/// `w = r_e/r - 1` for `r <= r_e` (in lattice units), `a_ij = -w_ij`, `a_ii = sum_j w_ij`; the outer
/// `layers` are Dirichlet with value 0.
pub fn mps_laplacian_3d(m: usize, re: f64) -> (CsrMatrix, Vec<f64>) {
    let layers = re.floor() as usize;
    let side = m + 2 * layers;
    let n = side * side * side;
    let idx = |x: usize, y: usize, z: usize| x + side * (y + side * z);
    let inside = |c: usize| c >= layers && c < layers + m;
    let map = UnknownMap::from_fn(n, |p| {
        inside(p % side) && inside((p / side) % side) && inside(p / (side * side))
    })
    .expect("map");
    let r = re.floor() as i64;
    let mut offsets = Vec::new();
    for dz in -r..=r {
        for dy in -r..=r {
            for dx in -r..=r {
                let d = ((dx * dx + dy * dy + dz * dz) as f64).sqrt();
                if d > 0.0 && d <= re {
                    offsets.push((dx, dy, dz, re / d - 1.0));
                }
            }
        }
    }
    let row = |p: usize| {
        let (x, y, z) = (p % side, (p / side) % side, p / (side * side));
        let mut e = Vec::with_capacity(offsets.len());
        let mut diag = 0.0;
        for &(dx, dy, dz, w) in &offsets {
            let (xx, yy, zz) = (x as i64 + dx, y as i64 + dy, z as i64 + dz);
            if xx < 0 || yy < 0 || zz < 0 {
                continue;
            }
            let (xx, yy, zz) = (xx as usize, yy as usize, zz as usize);
            if xx >= side || yy >= side || zz >= side {
                continue;
            }
            e.push((idx(xx, yy, zz), -w));
            diag += w;
        }
        (diag, e)
    };
    let known = vec![0.0; n];
    let (a, mut rhs) = assemble(n, &map, row, &known).expect("assemble");
    for (u, r) in rhs.iter_mut().enumerate() {
        *r += 1.0 + 0.1 * ((u % 7) as f64);
    }
    (a, rhs)
}

/// Non-symmetric 2-D convection-diffusion `-lap u + c u_x` (central differences, cell Peclet `c`)
/// on an `m x m` interior grid with zero Dirichlet boundary.
pub fn convection_diffusion_2d(m: usize, c: f64) -> CsrMatrix {
    let n = m * m;
    CsrMatrix::from_row_fn(n, |i| {
        let (x, y) = (i % m, i / m);
        let mut e = Vec::new();
        if x > 0 {
            e.push((i - 1, -1.0 - c / 2.0));
        }
        if x + 1 < m {
            e.push((i + 1, -1.0 + c / 2.0));
        }
        if y > 0 {
            e.push((i - m, -1.0));
        }
        if y + 1 < m {
            e.push((i + m, -1.0));
        }
        (4.0, e)
    })
    .expect("matrix")
}

/// Dense LU reference solution.
pub fn dense_solve(a: &CsrMatrix, b: &[f64]) -> Vec<f64> {
    let m: DMatrix<f64> = a.to_dense();
    let x = m
        .lu()
        .solve(&DVector::from_column_slice(b))
        .expect("non-singular");
    x.iter().copied().collect()
}

/// `||x - y|| / ||y||`.
pub fn rel_err(x: &[f64], y: &[f64]) -> f64 {
    let num: f64 = x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum();
    let den: f64 = y.iter().map(|b| b * b).sum();
    (num / den).sqrt()
}

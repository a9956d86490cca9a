//! Stage `beam`: the assumed modes of link 2 and the integrals built from them.
//!
//! Link 2 is a uniform Euler–Bernoulli beam of length `l`, clamped at joint 2, with a
//! tip body at its free end: mass `m_t` and rotary inertia `J_t` about its centre of
//! mass, which sits at the tip and turns with the beam's end slope. Its deflection in link 2's
//! rotating frame is `delta(x, t) = sum_j phi_j(x) q_j(t)`.
//!
//! # Mode shapes
//! Each mode is `phi(x) = s [cosh bx - cos bx - sigma (sinh bx - sin bx)]`, which is
//! clamped at `x = 0`; `sigma = (cosh bl + cos bl) / (sinh bl + sin bl)` frees the
//! bending moment at the tip. The shear condition at the tip gives the frequency
//! equation in `L = b l` (Meirovitch, *Fundamentals of Vibrations*, 2001, sec. 8.7):
//!
//! `1 + cos L cosh L + mu L (cos L sinh L - sin L cosh L) = 0`, `mu = m_t / (rho A l)`.
//!
//! With rotary inertia `J_t` the moment condition at the tip becomes
//! `E I phi''(l) = J_t omega^2 phi'(l)` and the equation gains the terms of
//! [`frequency_roots_with_inertia`] in `kappa = J_t / (rho A l^3)`.
//!
//! [`Boundary::ClampedMass`] uses the tip mass and inertia in this equation; [`Boundary::ClampedFree`]
//! sets `mu = kappa = 0` (the paper's frequencies), while the dynamics always carry the tip body.
//! `omega = L^2 / l^2 sqrt(E I / (rho A))`.
//!
//! The equation is solved divided by `cosh L` (bounded terms only), by a sign scan
//! and bisection to machine precision. The shapes are evaluated in the form
//! `cosh u - sigma sinh u = [(1 - sigma) e^u + (1 + sigma) e^-u] / 2` with `1 - sigma`
//! computed without subtraction, so that no `cosh - sinh` cancellation occurs:
//! high modes are as accurate as low ones.
//!
//! # Normalisation
//! Modes are orthonormal with respect to the eigenproblem's mass, scaled by the beam
//! mass: `int_0^l rho A phi_i phi_j dx + mu_bc (m_t phi_i(l) phi_j(l) + J_t phi_i'(l) phi_j'(l))
//! = rho A l delta_ij` with `mu_bc = 1` for clamped-mass and `0` for clamped-free; `phi_j(l) > 0`.
//! So `phi` is dimensionless, `q_j` is in metres, and the modal stiffness is
//! `rho A l omega_j^2`. (Clamped-free modes are *not* orthogonal once the tip mass
//! is added to the dynamics; the inertia matrix then has off-diagonal modal terms.)

use crate::error::Error;

/// Which boundary condition the eigenproblem of link 2 uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Clamped at joint 2, point mass at the tip: the physical eigenproblem.
    ClampedMass,
    /// Clamped at joint 2, free tip (tip mass left out of the eigenproblem, as the
    /// paper's printed frequencies do). The dynamics still carry the tip mass.
    ClampedFree,
}

impl Boundary {
    /// The scenario-file spelling: `"clamped-mass"` or `"clamped-free"`.
    pub fn name(self) -> &'static str {
        match self {
            Boundary::ClampedMass => "clamped-mass",
            Boundary::ClampedFree => "clamped-free",
        }
    }
}

/// Physical data of the flexible link, SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamParams {
    /// Length l, m.
    pub length: f64,
    /// Density rho, kg/m^3.
    pub density: f64,
    /// Cross-section area A, m^2.
    pub area: f64,
    /// Second moment of area I, m^4.
    pub area_moment: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Tip point mass m_t, kg.
    pub tip_mass: f64,
    /// Rotary inertia J_t of the tip body about its centre of mass (at the tip), kg m^2.
    pub tip_inertia: f64,
    /// Number of assumed modes n.
    pub modes: usize,
    /// Boundary condition of the eigenproblem.
    pub boundary: Boundary,
}

impl BeamParams {
    /// Mass per unit length rho A, kg/m.
    pub fn mass_per_length(&self) -> f64 {
        self.density * self.area
    }
    /// Beam mass rho A l (without the tip mass), kg.
    pub fn beam_mass(&self) -> f64 {
        self.mass_per_length() * self.length
    }
    /// Tip-mass ratio used by the eigenproblem: `m_t / (rho A l)` or 0 (clamped-free).
    pub fn eigen_mass_ratio(&self) -> f64 {
        match self.boundary {
            Boundary::ClampedMass => self.tip_mass / self.beam_mass(),
            Boundary::ClampedFree => 0.0,
        }
    }
    /// Tip-inertia ratio used by the eigenproblem: `J_t / (rho A l^3)` or 0 (clamped-free).
    pub fn eigen_inertia_ratio(&self) -> f64 {
        match self.boundary {
            Boundary::ClampedMass => self.tip_inertia / (self.beam_mass() * self.length * self.length),
            Boundary::ClampedFree => 0.0,
        }
    }
}

/// Largest number of modes a model may have.
pub const MAX_MODES: usize = 20;

/// One assumed mode: its eigenvalue and shape coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Dimensionless eigenvalue L = beta l.
    pub beta_l: f64,
    /// Wavenumber beta = L / l, 1/m.
    pub beta: f64,
    /// Natural frequency omega, rad/s.
    pub omega: f64,
    /// sigma = (cosh L + cos L) / (sinh L + sin L), dimensionless.
    pub sigma: f64,
    /// `(1 - sigma) e^L / 2`, computed without cancellation: the coefficient of
    /// `e^(u - L)` in `(1 - sigma) e^u / 2`.
    growing: f64,
    /// Normalisation factor s, dimensionless.
    pub scale: f64,
}

impl Mode {
    /// `[phi, phi', phi'', phi''']` at `x` (m): dimensionless, 1/m, 1/m^2, 1/m^3.
    pub fn eval(&self, x: f64) -> [f64; 4] {
        let u = self.beta * x;
        let l = self.beta_l;
        // (1 - sigma) e^u / 2 and (1 + sigma) e^-u / 2, both bounded on [0, L].
        let e_plus = self.growing * (u - l).exp();
        let e_minus = 0.5 * (1.0 + self.sigma) * (-u).exp();
        let (s, c) = u.sin_cos();
        let sig = self.sigma;
        let b = self.beta;
        let k = self.scale;
        [
            k * ((e_plus + e_minus) - c + sig * s),
            k * b * ((e_plus - e_minus) + s + sig * c),
            k * b * b * ((e_plus + e_minus) + c - sig * s),
            k * b * b * b * ((e_plus - e_minus) - s - sig * c),
        ]
    }

    /// phi(x) alone, dimensionless.
    pub fn phi(&self, x: f64) -> f64 {
        self.eval(x)[0]
    }
}

/// Frequency function divided by cosh L (every term bounded):
/// `sech L + cos L + mu L (cos L tanh L - sin L)`.
fn frequency_function(l: f64, mu: f64) -> f64 {
    let (s, c) = l.sin_cos();
    let e = (-l).exp();
    let e2 = e * e;
    let sech = 2.0 * e / (1.0 + e2);
    let tanh = (1.0 - e2) / (1.0 + e2);
    sech + c + mu * l * (c * tanh - s)
}

/// Frequency function of a clamped beam whose tip body has mass ratio `mu` and
/// rotary-inertia ratio `kappa = J_t / (rho A l^3)`, divided by cosh L:
/// `sech L + cos L + mu L (cos L tanh L - sin L) - kappa L^3 (cos L tanh L + sin L)
/// + mu kappa L^4 (sech L - cos L)`. With `kappa = 0` it is [`frequency_function`].
fn frequency_function_inertia(l: f64, mu: f64, kappa: f64) -> f64 {
    let (s, c) = l.sin_cos();
    let e = (-l).exp();
    let e2 = e * e;
    let sech = 2.0 * e / (1.0 + e2);
    let tanh = (1.0 - e2) / (1.0 + e2);
    let l3 = l * l * l;
    sech + c + mu * l * (c * tanh - s) - kappa * l3 * (c * tanh + s) + mu * kappa * l3 * l * (sech - c)
}

/// The first `n` positive roots L of the frequency equation for tip-mass ratio `mu`.
///
/// Roots are about pi apart; the scan step pi/64 cannot step over a pair, and each
/// bracket is bisected to the last bit.
///
/// ```
/// // Clamped-free beam: the textbook 1.8751, 4.6941.
/// let r = flexarm_core::beam::frequency_roots(2, 0.0).unwrap();
/// assert!((r[0] - 1.875104).abs() < 1e-6 && (r[1] - 4.694091).abs() < 1e-6);
/// ```
pub fn frequency_roots(n: usize, mu: f64) -> Result<Vec<f64>, Error> {
    frequency_roots_with_inertia(n, mu, 0.0)
}

/// The first `n` positive roots L of the frequency equation of a clamped beam whose
/// tip body has mass ratio `mu = m_t / (rho A l)` and rotary-inertia ratio
/// `kappa = J_t / (rho A l^3)` (the tip conditions `E I phi'' = J_t omega^2 phi'`,
/// `E I phi''' = -m_t omega^2 phi`):
///
/// `1 + cos L cosh L + mu L (cos L sinh L - sin L cosh L)
///  - kappa L^3 (cos L sinh L + sin L cosh L) + mu kappa L^4 (1 - cos L cosh L) = 0`
///
/// (e.g. Laura, Pombo and Susemihl 1974). `kappa = 0` is [`frequency_roots`] bit for bit.
pub fn frequency_roots_with_inertia(n: usize, mu: f64, kappa: f64) -> Result<Vec<f64>, Error> {
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(Error::Model(format!("tip-mass ratio must be finite and >= 0, got {mu}")));
    }
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(Error::Model(format!("tip-inertia ratio must be finite and >= 0, got {kappa}")));
    }
    if kappa != 0.0 {
        let f = |x| frequency_function_inertia(x, mu, kappa);
        let roots = scan_roots(n, &f, 1.0)?;
        // A tip body lowers every frequency, so the first root lies below the
        // clamped-free beam's 1.8751. Above it, the scan stepped over a pair: a
        // heavy body with a large rotary inertia has two roots (its translation and
        // its rotation on the beam) closer to 0 and to each other than the step.
        // Scan again from 0 on a geometric grid (1 % a step) up to pi/64.
        if roots[0] < CLAMPED_FREE_FIRST_ROOT {
            return Ok(roots);
        }
        let roots = scan_roots(n, &f, 1.01)?;
        if roots[0] >= CLAMPED_FREE_FIRST_ROOT {
            return Err(Error::Model(format!(
                "the clamped-mass frequency equation's first root could not be bracketed (tip-mass ratio {mu:e}, \
                 tip-inertia ratio {kappa:e}): the tip body is too heavy for the beam's modes"
            )));
        }
        return Ok(roots);
    }
    let h = std::f64::consts::PI / 64.0;
    let mut roots = Vec::with_capacity(n);
    let mut lo = 1e-9;
    let mut f_lo = frequency_function(lo, mu);
    while roots.len() < n {
        let hi = lo + h;
        let f_hi = frequency_function(hi, mu);
        if f_lo == 0.0 {
            roots.push(lo);
        } else if f_lo * f_hi < 0.0 {
            roots.push(bisect(|x| frequency_function(x, mu), lo, hi, f_lo));
        }
        lo = hi;
        f_lo = f_hi;
        if lo > 1e4 {
            return Err(Error::Model("frequency equation: roots not found".into()));
        }
    }
    Ok(roots)
}

/// The clamped-free beam's first root of `1 + cos L cosh L = 0`, an upper bound of
/// the first root with any tip body.
const CLAMPED_FREE_FIRST_ROOT: f64 = 1.875_104_068_711_961;

/// Sign scan and bisection of the first `n` positive roots of `f`: steps of pi/64,
/// and with `growth > 1` a geometric grid (each step `growth - 1` of the point)
/// from 1e-9 up to pi/64 first, for roots close to 0 and to each other.
fn scan_roots(n: usize, f: impl Fn(f64) -> f64, growth: f64) -> Result<Vec<f64>, Error> {
    let h = std::f64::consts::PI / 64.0;
    let mut roots = Vec::with_capacity(n);
    let mut lo = 1e-9;
    let mut f_lo = f(lo);
    while roots.len() < n {
        let hi = if growth > 1.0 && lo * growth < h { lo * growth } else { lo + h };
        let f_hi = f(hi);
        if f_lo == 0.0 {
            roots.push(lo);
        } else if f_lo * f_hi < 0.0 {
            roots.push(bisect(&f, lo, hi, f_lo));
        }
        lo = hi;
        f_lo = f_hi;
        if lo > 1e4 {
            return Err(Error::Model("frequency equation: roots not found".into()));
        }
    }
    Ok(roots)
}

fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if fa * fm < 0.0 {
            b = m;
        } else {
            a = m;
            fa = fm;
        }
    }
    0.5 * (a + b)
}

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        // Tricomi's initial guess, then Newton.
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            // p1 = P_n(z), p0 = P_{n-1}(z).
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// A composite Gauss–Legendre rule on [0, l]: `panels` panels of `order` points.
pub struct Quadrature {
    /// Abscissae, m.
    pub x: Vec<f64>,
    /// Weights, m.
    pub w: Vec<f64>,
}

impl Quadrature {
    /// Rule with `panels` equal panels of `order`-point Gauss–Legendre on [0, l].
    pub fn new(length: f64, panels: usize, order: usize) -> Self {
        let (gx, gw) = gauss_legendre(order);
        let hp = length / panels as f64;
        let mut x = Vec::with_capacity(panels * order);
        let mut w = Vec::with_capacity(panels * order);
        for p in 0..panels {
            let a = p as f64 * hp;
            for (xi, wi) in gx.iter().zip(&gw) {
                x.push(a + 0.5 * hp * (xi + 1.0));
                w.push(0.5 * hp * wi);
            }
        }
        Self { x, w }
    }

    /// Integral of `f` over [0, l].
    pub fn integrate(&self, f: impl Fn(f64) -> f64) -> f64 {
        self.x.iter().zip(&self.w).map(|(&x, &w)| w * f(x)).sum()
    }
}

/// The modes of link 2 and every integral the inertia and stiffness terms need.
///
/// Integrals use the *dynamic* mass distribution, `dm = rho A dx + m_t delta(x - l)`
/// (the tip mass is always in the dynamics, whatever the boundary condition); `B`
/// and `C` also hold the tip body's rotary inertia, `J_t phi_j'(l)` and
/// `J_t phi_j'(l) phi_k'(l)` (its kinetic energy `1/2 J_t (w12 + delta_dot'(l))^2`).
#[derive(Clone, Debug)]
pub struct BeamModes {
    /// The data the modes were built from.
    pub params: BeamParams,
    /// The n modes, lowest first.
    pub modes: Vec<Mode>,
    /// `A_j = int phi_j dm`, n, kg.
    pub a: Vec<f64>,
    /// `B_j = int x phi_j dm + J_t phi_j'(l)`, n, kg m.
    pub b: Vec<f64>,
    /// `C_jk = int phi_j phi_k dm + J_t phi_j'(l) phi_k'(l)`, n x n row-major, kg:
    /// the modal block of the inertia matrix.
    pub c: Vec<f64>,
    /// `Cd_jk = int phi_j phi_k dm`, n x n row-major, kg: C without the tip body's
    /// rotary inertia, the `q^T Cd q` that the deflection adds to link 2's inertia
    /// about joint 2 (equal to C when `J_t = 0`).
    pub cd: Vec<f64>,
    /// `K_jk = int E I phi_j'' phi_k'' dx`, n x n row-major, N/m.
    pub k: Vec<f64>,
    /// Geometric-stiffening integral `G_jk = int_0^l N(x) phi_j'(x) phi_k'(x) dx`,
    /// n x n row-major, kg m, with `N(x) = int_x^l xi dm(xi) = rho A (l^2 - x^2) / 2
    /// + m_t l` the centrifugal axial load per unit spin rate squared (docs/model.md,
    /// "Geometric stiffening"). Used only with `ArmParams::geometric_stiffening`.
    pub g: Vec<f64>,
    /// Axial-shortening integral `G1_jk = int_0^l (int_x^l dm) phi_j'(x) phi_k'(x) dx
    /// = int_0^l (rho A (l - x) + m_t) phi_j' phi_k' dx`, n x n row-major, kg/m: the
    /// axial load at x per unit axial acceleration of the base, and `int_0^l S(x) dm`,
    /// so that the first moment along the beam's axis is `sx - 1/2 q^T G1 q`
    /// (docs/model.md, "Axial shortening"). Used only with `axial_shortening`.
    pub g1: Vec<f64>,
    /// The tip's shortening matrix `S_l = S(l)`, `S_jk(x) = int_0^x phi_j' phi_k'`,
    /// n x n row-major, 1/m: the tip's axial shortening is `u_l = -1/2 q^T S_l q`
    /// (second order; docs/model.md, "Axial shortening").
    pub s_l: Vec<f64>,
    /// phi_j(l), n, dimensionless.
    pub tip: Vec<f64>,
    /// phi_j'(l): tip slope per unit q_j, n, 1/m.
    pub tip_slope: Vec<f64>,
}

/// Panels and points of the quadrature used for the mode integrals: exact to about
/// 1e-15 relative for up to [`MAX_MODES`] modes (checked against closed forms in tests).
const QUAD_PANELS: usize = 64;
const QUAD_ORDER: usize = 16;

impl BeamModes {
    /// Solves the eigenproblem and computes all mode-shape integrals.
    pub fn new(params: &BeamParams) -> Result<Self, Error> {
        let n = params.modes;
        if n == 0 || n > MAX_MODES {
            return Err(Error::Model(format!("modes must be in 1..={MAX_MODES}, got {n}")));
        }
        let l = params.length;
        let rho_a = params.mass_per_length();
        let ei = params.youngs_modulus * params.area_moment;
        let mu = params.eigen_mass_ratio();
        let kappa = params.eigen_inertia_ratio();
        let roots = frequency_roots_with_inertia(n, mu, kappa)?;
        let quad = Quadrature::new(l, QUAD_PANELS, QUAD_ORDER);
        let mut modes = Vec::with_capacity(n);
        for &bl in &roots {
            let e = (-bl).exp();
            let (s, c) = bl.sin_cos();
            let (sigma, growing) = if kappa == 0.0 {
                let d = 1.0 - e * e + 2.0 * s * e; // (sinh L + sin L) 2 e^-L
                let num = 1.0 + e * e + 2.0 * c * e; // (cosh L + cos L) 2 e^-L
                (num / d, (s - c - e) / d) // sigma, (1 - sigma) e^L / 2
            } else {
                // With rotary inertia, sigma from the shear condition
                // phi''' + mu L^4 phi / l^3 = 0, whose denominator
                // (cosh L + cos L) + mu L (sinh L - sin L) never vanishes:
                // sigma = [(sinh L - sin L) + mu L (cosh L - cos L)] / [...], all
                // times 2 e^-L, and 1 - sigma without cancellation.
                let ml = mu * bl;
                let d = (1.0 + e * e + 2.0 * c * e) + ml * (1.0 - e * e - 2.0 * s * e);
                let num = (1.0 - e * e - 2.0 * s * e) + ml * (1.0 + e * e - 2.0 * c * e);
                // (1 - sigma) e^L / 2 = [e^-L (1 - mu L) + cos L + sin L + mu L (cos L - sin L)] / d.
                (num / d, (e * (1.0 - ml) + c + s + ml * (c - s)) / d)
            };
            let mut mode = Mode {
                beta_l: bl,
                beta: bl / l,
                omega: bl * bl / (l * l) * (ei / rho_a).sqrt(),
                sigma,
                growing,
                scale: 1.0,
            };
            // Normalise in the eigenproblem's mass, sign so that phi(l) > 0.
            let tip = mode.phi(l);
            let mut norm2 = quad.integrate(|x| mode.phi(x).powi(2)) / l
                + mu * tip * tip;
            if kappa != 0.0 {
                // + J_t phi'(l)^2 / (rho A l) = kappa l^2 phi'(l)^2.
                norm2 += kappa * (l * mode.eval(l)[1]).powi(2);
            }
            mode.scale = tip.signum() / norm2.sqrt();
            modes.push(mode);
        }

        // Tabulate shapes and curvatures at the quadrature nodes once.
        let nq = quad.x.len();
        let mut phi = vec![0.0; n * nq];
        let mut curv = vec![0.0; n * nq];
        let mut slope = vec![0.0; n * nq];
        for (j, m) in modes.iter().enumerate() {
            for (i, &x) in quad.x.iter().enumerate() {
                let e = m.eval(x);
                phi[j * nq + i] = e[0];
                slope[j * nq + i] = e[1];
                curv[j * nq + i] = e[2];
            }
        }
        let mt = params.tip_mass;
        let jt = params.tip_inertia;
        let tip: Vec<f64> = modes.iter().map(|m| m.phi(l)).collect();
        let tip_slope: Vec<f64> = modes.iter().map(|m| m.eval(l)[1]).collect();
        let dot = |u: &[f64], v: &[f64], f: &dyn Fn(f64) -> f64| -> f64 {
            (0..nq).map(|i| quad.w[i] * f(quad.x[i]) * u[i] * v[i]).sum()
        };
        let ones = vec![1.0; nq];
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut cm = vec![0.0; n * n];
        let mut cd = vec![0.0; n * n];
        let mut km = vec![0.0; n * n];
        let mut gm = vec![0.0; n * n];
        let mut g1m = vec![0.0; n * n];
        let mut slm = vec![0.0; n * n];
        // Axial load per Omega^2 at x: int_x^l xi dm(xi).
        let axial = |x: f64| rho_a * (l * l - x * x) / 2.0 + mt * l;
        // Axial load per unit axial acceleration at x: int_x^l dm(xi).
        let axial1 = |x: f64| rho_a * (l - x) + mt;
        for j in 0..n {
            let pj = &phi[j * nq..(j + 1) * nq];
            a[j] = rho_a * dot(pj, &ones, &|_| 1.0) + mt * tip[j];
            b[j] = rho_a * dot(pj, &ones, &|x| x) + mt * l * tip[j];
            if jt != 0.0 {
                // The tip body turns with the beam's end: its rotary inertia adds
                // J_t phi_j'(l) to the moment about joint 2.
                b[j] += jt * tip_slope[j];
            }
            // Upper triangle, mirrored: C and K are exactly symmetric.
            for k in j..n {
                let pk = &phi[k * nq..(k + 1) * nq];
                cm[j * n + k] = rho_a * dot(pj, pk, &|_| 1.0) + mt * tip[j] * tip[k];
                cd[j * n + k] = cm[j * n + k];
                cd[k * n + j] = cm[j * n + k];
                if jt != 0.0 {
                    cm[j * n + k] += jt * tip_slope[j] * tip_slope[k];
                }
                km[j * n + k] =
                    ei * dot(&curv[j * nq..(j + 1) * nq], &curv[k * nq..(k + 1) * nq], &|_| 1.0);
                gm[j * n + k] = dot(&slope[j * nq..(j + 1) * nq], &slope[k * nq..(k + 1) * nq], &axial);
                gm[k * n + j] = gm[j * n + k];
                let (sj, sk) = (&slope[j * nq..(j + 1) * nq], &slope[k * nq..(k + 1) * nq]);
                g1m[j * n + k] = dot(sj, sk, &axial1);
                g1m[k * n + j] = g1m[j * n + k];
                slm[j * n + k] = dot(sj, sk, &|_| 1.0);
                slm[k * n + j] = slm[j * n + k];
                cm[k * n + j] = cm[j * n + k];
                km[k * n + j] = km[j * n + k];
            }
        }
        Ok(Self { params: params.clone(), modes, a, b, c: cm, cd, k: km, g: gm, g1: g1m, s_l: slm, tip, tip_slope })
    }

    /// Number of modes n.
    pub fn len(&self) -> usize {
        self.modes.len()
    }

    /// Always false: a model has at least one mode.
    pub fn is_empty(&self) -> bool {
        self.modes.is_empty()
    }

    /// Natural frequencies of the eigenproblem, rad/s, lowest first.
    pub fn natural_frequencies(&self) -> Vec<f64> {
        self.modes.iter().map(|m| m.omega).collect()
    }

    /// Deflection `delta(x) = sum phi_j(x) q_j` at `x` (m) for modal amplitudes `q` (m).
    pub fn deflection(&self, x: f64, q: &[f64]) -> f64 {
        self.modes.iter().zip(q).map(|(m, qj)| m.phi(x) * qj).sum()
    }

    /// Curvature `delta''(x) = sum phi_j''(x) q_j` at `x` (m) for modal amplitudes
    /// `q` (m), 1/m: the bending strain at the surface is `(h/2) delta''(x)`.
    pub fn curvature(&self, x: f64, q: &[f64]) -> f64 {
        self.modes.iter().zip(q).map(|(m, qj)| m.eval(x)[2] * qj).sum()
    }

    /// Tip deflection `delta(l) = sum phi_j(l) q_j`, m.
    #[inline]
    pub fn tip_deflection(&self, q: &[f64]) -> f64 {
        self.tip.iter().zip(q).map(|(p, qj)| p * qj).sum()
    }
}

/// `q^T S q` for a symmetric n x n row-major `S`: `q . (S q)`, each sum in order (the
/// form every caller of the axial shortening uses, equal to the bit to `dot(q, S q)`
/// with `S q` by rows, so that the tip's `u_l` is the same wherever it is computed).
#[inline]
pub fn quadratic_form(s: &[f64], q: &[f64]) -> f64 {
    let n = q.len();
    q.iter()
        .enumerate()
        .map(|(j, qj)| qj * s[j * n..(j + 1) * n].iter().zip(q).map(|(a, b)| a * b).sum::<f64>())
        .sum()
}

/// The axial shortening `u(x) = -1/2 q^T S(x) q` of the points of a beam,
/// `S_jk(x) = int_0^x phi_j' phi_k'` (docs/model.md, "Axial shortening"), at any
/// x without a quadrature over [0, x]: S at the ends of the panels of the mode
/// integrals' Gauss rule, tabulated once, plus the same Gauss rule on the part of
/// x's own panel up to x (16 slope evaluations per mode). Exact to the rule's
/// accuracy (1e-15 relative); at `x >= l` it is the tip's `-1/2 q^T S_l q` to the
/// bit. For drawing the bent beam (the log's scene), not for the equations of
/// motion, which need `S_l` and the integrals of [`BeamModes`] only.
#[derive(Clone, Debug)]
pub struct ShorteningTable {
    /// Panel length, m.
    panel: f64,
    /// S at the panel ends `p * panel`, `p = 0..=panels`, each n x n row-major, 1/m.
    ends: Vec<f64>,
    /// Gauss-Legendre nodes and weights on [-1, 1].
    gx: Vec<f64>,
    gw: Vec<f64>,
}

impl ShorteningTable {
    /// The table of `beam` (built once, with the model).
    pub fn new(beam: &BeamModes) -> Self {
        let n = beam.len();
        let l = beam.params.length;
        let quad = Quadrature::new(l, QUAD_PANELS, QUAD_ORDER);
        let mut ends = vec![0.0; (QUAD_PANELS + 1) * n * n];
        let mut acc = vec![0.0; n * n];
        let mut slope = vec![0.0; n];
        for (i, (&x, &w)) in quad.x.iter().zip(&quad.w).enumerate() {
            for (s, m) in slope.iter_mut().zip(&beam.modes) {
                *s = m.eval(x)[1];
            }
            for j in 0..n {
                for k in 0..n {
                    acc[j * n + k] += w * slope[j] * slope[k];
                }
            }
            if (i + 1) % QUAD_ORDER == 0 {
                let p = (i + 1) / QUAD_ORDER;
                ends[p * n * n..(p + 1) * n * n].copy_from_slice(&acc);
            }
        }
        let (gx, gw) = gauss_legendre(QUAD_ORDER);
        Self { panel: l / QUAD_PANELS as f64, ends, gx, gw }
    }

    /// `u(x) = -1/2 q^T S(x) q`, m (x clamped to [0, l]; `q` of `beam`'s length).
    pub fn shortening(&self, beam: &BeamModes, x: f64, q: &[f64]) -> f64 {
        let n = beam.len();
        if x >= beam.params.length {
            return -0.5 * quadratic_form(&beam.s_l, q);
        }
        if x <= 0.0 {
            return 0.0;
        }
        let p = ((x / self.panel) as usize).min(QUAD_PANELS - 1);
        let start = p as f64 * self.panel;
        let mut s = quadratic_form(&self.ends[p * n * n..(p + 1) * n * n], q);
        let h = 0.5 * (x - start);
        if h > 0.0 {
            for (gx, gw) in self.gx.iter().zip(&self.gw) {
                let xi = start + h * (gx + 1.0);
                let w: f64 = beam.modes.iter().zip(q).map(|(m, qj)| m.eval(xi)[1] * qj).sum();
                s += h * gw * w * w;
            }
        }
        -0.5 * s
    }
}

//! An independent finite-element model of a planar chain of links (flexible beams
//! or rigid bodies) for checking the assumed-modes model's natural frequencies.
//! It shares no code with flexarm: Hermite cubic Euler-Bernoulli bending and linear
//! axial bar elements, both with consistent mass (Przemieniecki 1968, ch. 5 and 11;
//! Cook et al., "Concepts and applications of FEA", 4th ed., sec. 11.3), rotated
//! to the global frame, with lumped bodies (point mass and rotary inertia) at
//! nodes, and joints that are locked (a shared rotation) or pins (separate
//! rotations, a hub inertia on the outboard side).
//!
//! Links are inextensible like the assumed-modes model: either exactly, by giving
//! every node of a link the same axial displacement (a linear constraint, so the
//! axial bar contributes mass but no strain), or through a finite axial stiffness
//! `EA` whose frequencies tend to the inextensible ones as `EA` grows
//! (tests/fe_frequencies.rs shows it).
//!
//! Constraints are imposed by writing every node's global displacement `(U, V)`
//! (m) and rotation (rad) as a linear combination of the reduced coordinates
//! (master-slave elimination): each element or body then adds `G^T A G` to the
//! reduced matrices, with `A` its local matrix and `G` its local DOFs in terms of
//! the reduced coordinates. The undamped problem `K x = omega^2 M x` is solved by
//! Cholesky reduction to a symmetric eigenproblem (nalgebra's `SymmetricEigen`),
//! refined by a shifted inverse (see `generalized_eigenvalues`).

use nalgebra::{DMatrix, SymmetricEigen};

/// A uniform Euler-Bernoulli beam, SI units.
#[derive(Clone, Copy, Debug)]
pub struct Beam {
    /// Length l, m.
    pub length: f64,
    /// Mass per unit length rho A, kg/m.
    pub mass_per_length: f64,
    /// Bending stiffness E I, N m^2.
    pub bending_stiffness: f64,
}

/// How a flexible link's axial direction is treated.
#[derive(Clone, Copy, Debug)]
pub enum Axial {
    /// Exactly inextensible: every node of the link has the same displacement
    /// along the link (the assumed-modes model's kinematics).
    Inextensible,
    /// A bar of axial stiffness E A, N (consistent mass either way).
    Stiffness(f64),
}

/// A rigid body at a node: a point mass and a rotary inertia about the node.
#[derive(Clone, Copy, Debug, Default)]
pub struct Body {
    /// Mass, kg.
    pub mass: f64,
    /// Rotary inertia about the node (the body's centre of mass), kg m^2.
    pub inertia: f64,
}

/// The joint at a link's root.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Joint {
    /// Held: the link's root rotation is the previous link's tip rotation (0 at
    /// the ground: clamped).
    Locked,
    /// A pin without torque: the link's root turns on its own (a zero-frequency
    /// rigid-body mode).
    Free,
}

/// What a link is made of.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// A flexible beam meshed with `elements` equal elements.
    Flexible { beam: Beam, elements: usize, axial: Axial },
    /// A rigid link of `length` m with its body (mass m, rotary inertia I about its
    /// centre of mass) at `com` m from the root along the link.
    Rigid { length: f64, body: Body, com: f64 },
}

/// One link of the chain.
#[derive(Clone, Copy, Debug)]
pub struct Link {
    /// Beam or rigid body.
    pub kind: Kind,
    /// Angle from the previous link's direction (from the global X axis for the
    /// first link), rad: the joint angle of the undeformed pose.
    pub angle: f64,
    /// The joint at the root.
    pub joint: Joint,
    /// Rotary inertia turning with the link's root (the joint's hub on this
    /// link's side), kg m^2.
    pub hub_inertia: f64,
    /// The body at the link's tip (turning with the tip's slope).
    pub tip_body: Body,
}

/// A linear combination of the reduced coordinates: `(index, coefficient)`.
type Combo = Vec<(usize, f64)>;

fn scaled(a: &Combo, s: f64) -> Combo {
    a.iter().map(|&(i, c)| (i, c * s)).collect()
}

fn sum(a: &Combo, b: &Combo) -> Combo {
    a.iter().chain(b.iter()).copied().collect()
}

/// A node's small motion in the global frame: translation `(U, V)`, m, and
/// rotation, rad, each a combination of the reduced coordinates.
#[derive(Clone, Debug, Default)]
struct Node {
    u: Combo,
    v: Combo,
    rot: Combo,
}

impl Node {
    /// The displacement's component along the unit vector `(cx, cy)`.
    fn along(&self, cx: f64, cy: f64) -> Combo {
        sum(&scaled(&self.u, cx), &scaled(&self.v, cy))
    }
}

/// Element and body matrices with their local DOFs, assembled at the end.
#[derive(Default)]
struct Assembly {
    dofs: usize,
    stiffness: Vec<(Vec<Combo>, DMatrix<f64>)>,
    mass: Vec<(Vec<Combo>, DMatrix<f64>)>,
}

impl Assembly {
    fn new_dof(&mut self) -> Combo {
        self.dofs += 1;
        vec![(self.dofs - 1, 1.0)]
    }

    /// `sum G^T A G` over `terms`, dofs x dofs.
    fn assemble(&self, terms: &[(Vec<Combo>, DMatrix<f64>)]) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(self.dofs, self.dofs);
        for (local, a) in terms {
            let mut g = DMatrix::zeros(local.len(), self.dofs);
            for (r, combo) in local.iter().enumerate() {
                for &(i, c) in combo {
                    g[(r, i)] += c;
                }
            }
            out += g.transpose() * a * &g;
        }
        out
    }

    fn add_body(&mut self, node: &Node, body: Body) {
        if body.mass != 0.0 {
            self.mass.push((vec![node.u.clone(), node.v.clone()], DMatrix::identity(2, 2) * body.mass));
        }
        self.add_inertia(&node.rot, body.inertia);
    }

    fn add_inertia(&mut self, rot: &Combo, inertia: f64) {
        if inertia != 0.0 {
            self.mass.push((vec![rot.clone()], DMatrix::from_element(1, 1, inertia)));
        }
    }
}

/// Bending stiffness of a Hermite cubic element of length h, DOFs `[w1, phi1, w2, phi2]`, N/m.
fn bending_stiffness(ei: f64, h: f64) -> DMatrix<f64> {
    let k = [
        [12.0, 6.0 * h, -12.0, 6.0 * h],
        [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
        [-12.0, -6.0 * h, 12.0, -6.0 * h],
        [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
    ];
    DMatrix::from_fn(4, 4, |i, j| k[i][j] * ei / h.powi(3))
}

/// Consistent mass of the same element, kg.
fn bending_mass(rho_a: f64, h: f64) -> DMatrix<f64> {
    let m = [
        [156.0, 22.0 * h, 54.0, -13.0 * h],
        [22.0 * h, 4.0 * h * h, 13.0 * h, -3.0 * h * h],
        [54.0, 13.0 * h, 156.0, -22.0 * h],
        [-13.0 * h, -3.0 * h * h, -22.0 * h, 4.0 * h * h],
    ];
    DMatrix::from_fn(4, 4, |i, j| m[i][j] * rho_a * h / 420.0)
}

/// The reduced mass and stiffness matrices of `links` (from the ground outwards),
/// and the number of free joints (zero-frequency modes).
fn matrices(links: &[Link]) -> (DMatrix<f64>, DMatrix<f64>, usize) {
    let mut asm = Assembly::default();
    // The ground: a fixed node.
    let mut tip = Node::default();
    let mut direction = 0.0;
    let mut free = 0;
    for link in links {
        direction += link.angle;
        let (ex, ey) = (direction.cos(), direction.sin());
        let (nx, ny) = (-ey, ex);
        // The root turns with the previous tip (locked) or on its own (pin).
        let rot = match link.joint {
            Joint::Locked => tip.rot.clone(),
            Joint::Free => {
                free += 1;
                asm.new_dof()
            }
        };
        let root = Node { u: tip.u.clone(), v: tip.v.clone(), rot };
        asm.add_inertia(&root.rot, link.hub_inertia);
        tip = match link.kind {
            Kind::Rigid { length, body, com } => {
                // A point s along the link moves by d_root + rot s n (small rotation).
                let at = |s: f64| Node {
                    u: sum(&root.u, &scaled(&root.rot, s * nx)),
                    v: sum(&root.v, &scaled(&root.rot, s * ny)),
                    rot: root.rot.clone(),
                };
                asm.add_body(&at(com), body);
                at(length)
            }
            Kind::Flexible { beam, elements, axial } => {
                assert!(elements > 0, "a flexible link needs at least one element");
                let h = beam.length / elements as f64;
                // Local DOFs of the root: axial a, transverse w, rotation.
                let mut prev = (root.along(ex, ey), root.along(nx, ny), root.rot.clone());
                for _ in 0..elements {
                    let a = match axial {
                        // Inextensible: the root's axial displacement everywhere.
                        Axial::Inextensible => prev.0.clone(),
                        Axial::Stiffness(_) => asm.new_dof(),
                    };
                    let next = (a, asm.new_dof(), asm.new_dof());
                    let bend = vec![prev.1.clone(), prev.2.clone(), next.1.clone(), next.2.clone()];
                    asm.stiffness.push((bend.clone(), bending_stiffness(beam.bending_stiffness, h)));
                    asm.mass.push((bend, bending_mass(beam.mass_per_length, h)));
                    // The bar: consistent mass rho A h / 6 [[2, 1], [1, 2]], stiffness EA / h [[1, -1], [-1, 1]].
                    let bar = vec![prev.0.clone(), next.0.clone()];
                    let m = beam.mass_per_length * h / 6.0;
                    asm.mass.push((bar.clone(), DMatrix::from_row_slice(2, 2, &[2.0 * m, m, m, 2.0 * m])));
                    if let Axial::Stiffness(ea) = axial {
                        let k = ea / h;
                        asm.stiffness.push((bar, DMatrix::from_row_slice(2, 2, &[k, -k, -k, k])));
                    }
                    prev = next;
                }
                // Back to global: d = a e + w n.
                let (a, w, rot) = prev;
                Node { u: sum(&scaled(&a, ex), &scaled(&w, nx)), v: sum(&scaled(&a, ey), &scaled(&w, ny)), rot }
            }
        };
        asm.add_body(&tip, link.tip_body);
    }
    (asm.assemble(&asm.mass), asm.assemble(&asm.stiffness), free)
}

/// The eigenvalues omega^2 (rad^2/s^2) of `K x = omega^2 M x`, ascending, all of
/// them (the free joints' zero ones included).
pub fn eigenvalues(links: &[Link]) -> Vec<f64> {
    let (m, k, free) = matrices(links);
    generalized_eigenvalues(&m, &k, free)
}

/// `K x = omega^2 M x` in two passes. First the Cholesky reduction `M = L L^T`,
/// the eigenvalues of `L^-1 K L^-T`: backward stable, but each is off by about
/// `eps omega_max^2`, which on a fine mesh (omega_max^2 / omega_1^2 ~ 60 n^4 for a
/// cantilever of n elements) costs the first mode ~1e-8 at 32 elements. Then the
/// shifted inverse about the first flexible eigenvalue `s`: the eigenvalues
/// `1 / (omega^2 + s)` of `L_s^-1 M L_s^-T`, `K + s M = L_s L_s^T`, whose largest
/// (the low modes) carry errors of `eps` relative to the largest, `1 / s`: a few
/// eps in omega_1^2, `eps omega_k^2 / omega_1^2` in mode k.
fn generalized_eigenvalues(m: &DMatrix<f64>, k: &DMatrix<f64>, free: usize) -> Vec<f64> {
    // L^-1 A L^-T = L^-1 (L^-1 A)^T for a symmetric A, symmetrised against rounding.
    let reduced = |l: &DMatrix<f64>, a: &DMatrix<f64>| {
        let x = l.solve_lower_triangular(a).expect("L is invertible");
        let y = l.solve_lower_triangular(&x.transpose()).expect("L is invertible");
        (&y + y.transpose()) * 0.5
    };
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v
    };
    let l = m.clone().cholesky().expect("the mass matrix is positive definite").l();
    let rough = sorted(SymmetricEigen::new(reduced(&l, k)).eigenvalues.iter().copied().collect());
    let shift = rough[free.min(rough.len() - 1)];
    assert!(shift > 0.0, "no positive eigenvalue: {shift}");
    let ls = (k + m * shift).cholesky().expect("K + s M is positive definite").l();
    let mu = SymmetricEigen::new(reduced(&ls, m)).eigenvalues;
    sorted(mu.iter().map(|&u| 1.0 / u - shift).collect())
}

/// The natural frequencies of `links`, Hz, ascending, without the free joints'
/// zero-frequency modes (checked to be zero: below 1e-8 of the first flexible one).
pub fn frequencies_hz(links: &[Link]) -> Vec<f64> {
    let (m, k, free) = matrices(links);
    let w2 = generalized_eigenvalues(&m, &k, free);
    assert!(w2.len() > free, "no flexible mode");
    for &z in &w2[..free] {
        assert!(z.abs() < 1e-8 * w2[free], "rigid-body eigenvalue {z:e} against the first flexible {:e}", w2[free]);
    }
    w2[free..].iter().map(|&x| x.sqrt() / (2.0 * std::f64::consts::PI)).collect()
}

/// The two-link arm of flexarm (link 1 from joint 1, link 2 from joint 2), for
/// comparison with the assumed-modes model.
#[derive(Clone, Copy, Debug)]
pub struct TwoLinkArm {
    /// Link 1: a beam, or a rigid link (its body = flexarm's `arm.link1` mass,
    /// inertia about the centre of mass and com).
    pub link1: Kind,
    /// The body carried at link 1's tip, turning with link 1's tip (motor 2's
    /// housing: `arm.link2.hub_mass`, and the rotary inertia fixed to link 1's tip).
    pub hub_body: Body,
    /// Link 2 (a flexible beam in flexarm).
    pub link2: Kind,
    /// The body at link 2's tip (`arm.link2.tip_mass`, `tip_inertia`).
    pub tip_body: Body,
    /// Rotary inertia at joint 1 turning with link 1, and at joint 2 turning with
    /// link 2 (`arm.link2.hub_inertia`), kg m^2.
    pub hub_inertia: [f64; 2],
    /// The elbow angle theta2 of the undeformed pose, rad (theta1 does not change
    /// the frequencies).
    pub elbow: f64,
    /// Joint 1 (Locked: clamped to the ground; Free: a pin) and joint 2 (Locked:
    /// a rigid connection; Free: a pin).
    pub joints: [Joint; 2],
}

impl TwoLinkArm {
    /// The chain of two links.
    pub fn links(&self) -> [Link; 2] {
        [
            Link {
                kind: self.link1,
                angle: 0.0,
                joint: self.joints[0],
                hub_inertia: self.hub_inertia[0],
                tip_body: self.hub_body,
            },
            Link {
                kind: self.link2,
                angle: self.elbow,
                joint: self.joints[1],
                hub_inertia: self.hub_inertia[1],
                tip_body: self.tip_body,
            },
        ]
    }

    /// The natural frequencies, Hz, ascending, without the free joints' zero ones.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        frequencies_hz(&self.links())
    }
}

/// A flexible link kind: `beam` meshed with `elements`, exactly inextensible.
pub fn flexible(beam: Beam, elements: usize) -> Kind {
    Kind::Flexible { beam, elements, axial: Axial::Inextensible }
}

/// A single flexible link on joint `joint` (Locked: a cantilever; Free: a pinned
/// hub of inertia `hub_inertia`) carrying `tip_body`.
pub fn single_link(beam: Beam, elements: usize, joint: Joint, hub_inertia: f64, tip_body: Body) -> [Link; 1] {
    [Link { kind: flexible(beam, elements), angle: 0.0, joint, hub_inertia, tip_body }]
}

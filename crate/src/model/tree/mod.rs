//! A planar kinematic tree of rigid bodies joined by revolute joints, on a
//! fixed or a floating root, with named contact points: the model of the
//! articulated characters of Witkin & Kass (1988), a lamp hopping on heel
//! and toe, a hopper, a biped whose two legs hang from one torso end.
//!
//! # Conventions
//!
//! They extend the serial chain's ([`crate::model::chain`]), so that a fixed
//! serial tree is that chain:
//!
//! * body i has a revolute joint at its proximal end o_i, the origin of its
//!   frame; its axis e_i = (cos φ_i, sin φ_i) points along the body and
//!   n_i = (−sin φ_i, cos φ_i) across it. A point (a, b) of body i (`along`,
//!   `across`) is at o_i + a e_i + b n_i, its centre of mass at
//!   c_i = o_i + l_c,i e_i;
//! * body 0 is the root; every other body has an earlier body as parent
//!   (so the bodies are in topological order, and no cycle can be written)
//!   and hangs from the point [`Body::attach`] of it, by default the
//!   parent's far end (l_p, 0);
//! * angles are relative: φ_i = φ_p(i) + q_i, so q_i = 0 lays body i along
//!   its parent. The root's angle φ_0 is measured from +x;
//! * [`Root::Fixed`]: the root's joint sits at the origin and
//!   q = [q_0, …, q_{n−1}] (n = number of bodies), every joint actuated;
//! * [`Root::Floating`]: q = [x, y, φ_0, q_1, …, q_{n−1}], (x, y) the root's
//!   proximal end o_0; the first three coordinates are unactuated and u
//!   drives the joints q_1 … q_{n−1}. With x = y = 0 the kinematics are
//!   those of the fixed tree;
//! * the state is x = [q; q̇], gravity acts along −y with magnitude
//!   [`Tree::gravity`].
//!
//! In both cases the actuated coordinates are the last [`Tree::nu`] ones,
//! so S = [0; I] and the equations of motion are M(q) q̈ + h(q, q̇) = S u.
//!
//! # Files
//!
//! * [`kinematics`]: body frames, point positions, velocities, Jacobians
//!   and the drift J̇ q̇;
//! * [`dynamics`]: M(q) by composite rigid bodies, h(q, q̇) by recursive
//!   Newton–Euler, forward dynamics;
//! * [`energy`]: kinetic and potential energy, linear and angular momentum;
//! * [`contact`]: forward dynamics with rigid point contacts (the KKT
//!   system), [`impact`]: the plastic impact map; both solve in constraint
//!   space through `schur`, the pseudo-inverse of J M⁻¹ Jᵀ;
//! * [`phases`]: contact schedules and the discrete step they make of the
//!   dynamics, impacts at touchdown included; [`character`]: a tree, its
//!   schedule, integrator and time step as a problem's discrete model.

pub mod character;
pub mod contact;
pub mod dynamics;
pub mod energy;
pub mod impact;
pub mod kinematics;
pub mod phases;
pub(crate) mod schur;

#[cfg(test)]
pub(crate) mod fixtures;

use super::chain::{Chain, Link};
use crate::error::ModelError;
use serde::{Deserialize, Serialize};

/// Most bodies in a tree (a biped with arms, head and feet has 11).
pub const MAX_BODIES: usize = 12;
/// Most generalised coordinates: a floating root adds two to the bodies.
pub const MAX_DOF: usize = MAX_BODIES + 2;
/// Most contact points on a tree.
pub const MAX_CONTACTS: usize = 8;
/// Most constraint rows: x and y of every contact point.
pub const MAX_ROWS: usize = 2 * MAX_CONTACTS;

/// One rigid body with the revolute joint at its proximal end; the inertial
/// fields mirror [`Link`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Body {
    /// The body it hangs from, an earlier one; `None` for the root, body 0.
    pub parent: Option<usize>,
    /// Where the joint sits on the parent, (along, across) in the parent's
    /// frame, m; `None` for the parent's far end (l_p, 0).
    #[serde(default)]
    pub attach: Option<[f64; 2]>,
    /// Mass m, kg.
    pub mass: f64,
    /// Length l (joint to far end), m.
    pub length: f64,
    /// Distance l_c from the joint to the centre of mass, along the body, m.
    pub com: f64,
    /// Rotational inertia I about the centre of mass, kg·m².
    pub inertia: f64,
}

impl Body {
    /// A uniform rod (l_c = l/2, I = m l²/12) hanging from the far end of
    /// `parent`.
    pub fn rod(parent: Option<usize>, mass: f64, length: f64) -> Body {
        Body::from_link(parent, &Link::rod(mass, length))
    }

    /// A body with the inertial parameters of a chain link.
    pub fn from_link(parent: Option<usize>, link: &Link) -> Body {
        Body {
            parent,
            attach: None,
            mass: link.mass,
            length: link.length,
            com: link.com,
            inertia: link.inertia,
        }
    }

    /// The same body hanging from the point (along, across) of its parent.
    pub fn at(self, along: f64, across: f64) -> Body {
        Body {
            attach: Some([along, across]),
            ..self
        }
    }
}

/// How the root body is held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(rename_all = "kebab-case")]
pub enum Root {
    /// A revolute joint at the origin: the fixed-base chain's case.
    #[default]
    Fixed,
    /// Free in the plane: (x, y, φ_0) are unactuated coordinates.
    Floating,
}

/// A named point fixed on a body, which may touch the ground (a heel, a toe).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Contact {
    pub name: String,
    pub body: usize,
    /// Position along the body from its joint, m.
    pub along: f64,
    /// Position across the body (towards n_i), m.
    #[serde(default)]
    pub across: f64,
}

impl Contact {
    pub fn new(name: &str, body: usize, along: f64, across: f64) -> Contact {
        Contact {
            name: name.to_string(),
            body,
            along,
            across,
        }
    }
}

/// A planar kinematic tree: bodies in topological order, the root's kind,
/// contact points and gravity (along −y).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Tree {
    pub bodies: Vec<Body>,
    #[serde(default)]
    pub root: Root,
    #[serde(default)]
    pub contacts: Vec<Contact>,
    #[serde(default = "super::chain::default_gravity")]
    pub gravity: f64,
}

impl Tree {
    /// The fixed serial tree of a chain: body i hangs from the far end of
    /// body i − 1, and its dynamics are the chain's.
    pub fn from_chain(chain: &Chain) -> Tree {
        Tree {
            bodies: chain
                .links
                .iter()
                .enumerate()
                .map(|(i, l)| Body::from_link(i.checked_sub(1), l))
                .collect(),
            root: Root::Fixed,
            contacts: Vec::new(),
            gravity: chain.gravity,
        }
    }

    /// Number of bodies.
    pub fn n(&self) -> usize {
        self.bodies.len()
    }

    /// Number of generalised coordinates: n, or n + 2 on a floating root.
    pub fn dof(&self) -> usize {
        self.n() + self.base()
    }

    /// Number of controls: every joint on a fixed root, all but the root's
    /// three coordinates on a floating one. They drive the last `nu`
    /// coordinates.
    pub fn nu(&self) -> usize {
        match self.root {
            Root::Fixed => self.n(),
            Root::Floating => self.n() - 1,
        }
    }

    /// Index of the first angle in q: 0, or 2 after (x, y).
    pub fn base(&self) -> usize {
        match self.root {
            Root::Fixed => 0,
            Root::Floating => 2,
        }
    }

    /// Index in q of body i's joint angle (φ_0 for the root).
    pub fn angle_index(&self, body: usize) -> usize {
        self.base() + body
    }

    /// Where body i ≥ 1 hangs on its parent, (along, across).
    pub fn attachment(&self, body: usize) -> [f64; 2] {
        let b = &self.bodies[body];
        match (b.attach, b.parent) {
            (Some(a), _) => a,
            (None, Some(p)) => [self.bodies[p].length, 0.0],
            (None, None) => [0.0, 0.0],
        }
    }

    /// Whether body `a` is body `b` or one of its ancestors.
    pub fn supports(&self, a: usize, b: usize) -> bool {
        let mut k = Some(b);
        while let Some(i) = k {
            if i == a {
                return true;
            }
            if i < a {
                return false;
            }
            k = self.bodies[i].parent;
        }
        false
    }

    /// The index of the contact point called `name`.
    pub fn contact(&self, name: &str) -> Option<usize> {
        self.contacts.iter().position(|c| c.name == name)
    }

    /// Checks the tree; each error names its field (`bodies[2].parent`,
    /// `contacts[0].body`).
    ///
    /// Beyond finite, positive masses and lengths and non-negative
    /// inertias, M(q) must be positive definite for every q, that is no
    /// velocity q̇ ≠ 0 may have zero kinetic energy: every body needs
    /// rotational inertia about its own joint (I > 0 or l_c > 0), and a
    /// floating root needs I > 0, or a point-mass root could turn about its
    /// centre of mass with (x, y) moving to match.
    pub fn validate(&self) -> Result<(), ModelError> {
        let n = self.n();
        if n == 0 || n > MAX_BODIES {
            return Err(ModelError::TreeBodyCount {
                got: n,
                max: MAX_BODIES,
            });
        }
        if !self.gravity.is_finite() {
            return Err(ModelError::TreeGravity(self.gravity));
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let earlier = match b.parent {
                None => i == 0,
                Some(p) => i > 0 && p < i,
            };
            if !earlier {
                return Err(ModelError::TreeParent {
                    body: i,
                    parent: b.parent,
                });
            }
            let bad = |field, value, expected| {
                Err(ModelError::TreeBody {
                    body: i,
                    field,
                    value,
                    expected,
                })
            };
            for (field, value) in [("mass", b.mass), ("length", b.length)] {
                if !(value.is_finite() && value > 0.0) {
                    return bad(field, value, "finite and positive");
                }
            }
            if !(b.inertia.is_finite() && b.inertia >= 0.0) {
                return bad("inertia", b.inertia, "finite and non-negative");
            }
            if !(b.com.is_finite() && b.com >= 0.0 && b.com <= b.length) {
                return bad("com", b.com, "within [0, length]");
            }
            if b.inertia == 0.0 && b.com == 0.0 {
                return bad(
                    "inertia",
                    0.0,
                    "positive when the centre of mass is on the joint",
                );
            }
            if i == 0 && self.root == Root::Floating && b.inertia == 0.0 {
                return bad("inertia", 0.0, "positive on a floating root");
            }
            if let Some(a) = b.attach {
                for (field, value) in [("attach[0]", a[0]), ("attach[1]", a[1])] {
                    if !value.is_finite() {
                        return bad(field, value, "finite");
                    }
                }
            }
        }
        if self.contacts.len() > MAX_CONTACTS {
            return Err(ModelError::ContactCount {
                got: self.contacts.len(),
                max: MAX_CONTACTS,
            });
        }
        for (k, c) in self.contacts.iter().enumerate() {
            if c.body >= n {
                return Err(ModelError::ContactBody {
                    contact: k,
                    body: c.body,
                    bodies: n,
                });
            }
            for (field, value) in [("along", c.along), ("across", c.across)] {
                if !value.is_finite() {
                    return Err(ModelError::ContactValue {
                        contact: k,
                        field,
                        value,
                    });
                }
            }
            if self.contacts[..k].iter().any(|e| e.name == c.name) {
                return Err(ModelError::ContactName {
                    contact: k,
                    name: c.name.clone(),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::{biped, lamp};
    use super::*;
    use crate::error::FieldError;

    fn err(t: &Tree) -> ModelError {
        t.validate().unwrap_err()
    }

    #[test]
    fn the_example_trees_are_valid_and_sized() {
        let l = lamp();
        assert_eq!(l.validate(), Ok(()));
        assert_eq!((l.n(), l.dof(), l.nu()), (3, 5, 2));
        let b = biped();
        assert_eq!(b.validate(), Ok(()));
        assert_eq!((b.n(), b.dof(), b.nu()), (5, 7, 4));
        let c = Tree::from_chain(&Chain::uniform(4, 1.0, 0.5));
        assert_eq!(c.validate(), Ok(()));
        assert_eq!((c.n(), c.dof(), c.nu()), (4, 4, 4));
        assert_eq!(b.contact("right foot"), Some(1));
        assert!(b.supports(0, 4) && b.supports(3, 4) && !b.supports(1, 4));
    }

    /// Each bad input is its own typed error, naming the field.
    #[test]
    fn each_bad_field_is_a_typed_error_naming_it() {
        let b = biped();
        // A parent that is not an earlier body: itself, a later one (which
        // is how a cycle would have to be written), none, or one on the root.
        for (body, parent) in [(2, Some(2)), (2, Some(4)), (3, None), (0, Some(1))] {
            let mut t = b.clone();
            t.bodies[body].parent = parent;
            let e = err(&t);
            assert_eq!(e, ModelError::TreeParent { body, parent });
            assert_eq!(e.field(), format!("bodies[{body}].parent"));
            assert_eq!(
                FieldError::from(e).field,
                format!("tree.bodies[{body}].parent")
            );
        }
        let mut t = b.clone();
        t.bodies[2].parent = Some(4);
        assert_eq!(
            err(&t).to_string(),
            "parent 4 of body 2 is not an earlier body (0..2)"
        );
        type Spoil = fn(&mut Body);
        let cases: [(&str, Spoil, f64); 7] = [
            ("mass", |b| b.mass = -1.0, -1.0),
            ("mass", |b| b.mass = f64::NAN, f64::NAN),
            ("length", |b| b.length = f64::INFINITY, f64::INFINITY),
            ("inertia", |b| b.inertia = -0.1, -0.1),
            ("com", |b| b.com = 2.0, 2.0),
            ("attach[1]", |b| b.attach = Some([0.0, f64::NAN]), f64::NAN),
            (
                "inertia",
                |b| {
                    b.inertia = 0.0;
                    b.com = 0.0
                },
                0.0,
            ),
        ];
        for (field, spoil, value) in cases {
            let mut t = b.clone();
            spoil(&mut t.bodies[2]);
            match err(&t) {
                ModelError::TreeBody {
                    body: 2,
                    field: f,
                    value: v,
                    ..
                } => {
                    assert_eq!(f, field);
                    assert!(v == value || (v.is_nan() && value.is_nan()), "{v}");
                }
                e => panic!("{field}: {e:?}"),
            }
            assert_eq!(err(&t).field(), format!("bodies[2].{field}"));
        }
        let mut t = b.clone();
        t.bodies[1].mass = -1.0;
        assert_eq!(
            err(&t).to_string(),
            "mass of body 1 must be finite and positive, got -1"
        );
        let mut t = b.clone();
        t.bodies[0].inertia = 0.0;
        assert_eq!(err(&t).field(), "bodies[0].inertia");
        let mut t = b.clone();
        t.contacts[1].body = 5;
        let e = err(&t);
        assert_eq!(
            e,
            ModelError::ContactBody {
                contact: 1,
                body: 5,
                bodies: 5
            }
        );
        assert_eq!(e.field(), "contacts[1].body");
        let mut t = b.clone();
        t.contacts[0].across = f64::NEG_INFINITY;
        assert_eq!(err(&t).field(), "contacts[0].across");
        let mut t = b.clone();
        t.contacts[1].name = t.contacts[0].name.clone();
        assert_eq!(err(&t).field(), "contacts[1].name");
        let mut t = b.clone();
        t.gravity = f64::NAN;
        assert_eq!(err(&t).field(), "gravity");
        let mut t = b.clone();
        t.bodies.clear();
        assert_eq!(
            err(&t),
            ModelError::TreeBodyCount {
                got: 0,
                max: MAX_BODIES
            }
        );
        let mut t = b.clone();
        t.contacts = vec![Contact::new("p", 0, 0.0, 0.0); MAX_CONTACTS + 1];
        assert_eq!(err(&t).field(), "contacts");
        // The chain's errors keep their paths under `chain`.
        let e = ModelError::Gravity(f64::NAN);
        assert_eq!(FieldError::from(e).field, "chain.gravity");
    }

    /// The serde form: optional fields default, the root in kebab case.
    #[test]
    fn json_form_round_trips_with_defaults() {
        let t: Tree = serde_json::from_str(
            r#"{"bodies": [{"parent": null, "mass": 1, "length": 0.5, "com": 0.25, "inertia": 0.02},
                           {"parent": 0, "attach": [0.1, 0.0], "mass": 1, "length": 0.5, "com": 0.25, "inertia": 0.02}],
                "root": "floating", "contacts": [{"name": "toe", "body": 1, "along": 0.5}]}"#,
        )
        .unwrap();
        assert_eq!(t.root, Root::Floating);
        assert_eq!(t.gravity, 9.81);
        assert_eq!(t.attachment(1), [0.1, 0.0]);
        assert_eq!(t.contacts[0].across, 0.0);
        assert_eq!(t.validate(), Ok(()));
        let back: Tree = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(back, t);
    }
}

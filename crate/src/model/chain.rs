//! Chain parameters and their validation.

use crate::error::{FieldError, ModelError};
use serde::{Deserialize, Serialize};

/// Longest chain supported. The dynamics keep per-link scratch on the stack in
/// arrays of this size, so evaluation never allocates.
pub const MAX_LINKS: usize = crate::numeric::MAX_LINKS;

/// One rigid link, hinged at its proximal end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Link {
    /// Mass m, kg.
    pub mass: f64,
    /// Length l (joint to joint), m.
    pub length: f64,
    /// Distance l_c from the proximal joint to the centre of mass, along the link, m.
    pub com: f64,
    /// Rotational inertia I about the centre of mass, kg·m².
    pub inertia: f64,
}

impl Link {
    /// A uniform rod: l_c = l/2, I = m l²/12.
    pub fn rod(mass: f64, length: f64) -> Self {
        Link {
            mass,
            length,
            com: 0.5 * length,
            inertia: mass * length * length / 12.0,
        }
    }
}

/// A planar serial chain of revolute joints. Joint 1 is at the origin and its
/// angle is measured from +x; every further angle is relative to the parent
/// link. Gravity acts along −y with magnitude `gravity`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Chain {
    pub links: Vec<Link>,
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

pub fn default_gravity() -> f64 {
    9.81
}

/// No links: the `chain` of a problem whose plant is a tree.
impl Default for Chain {
    fn default() -> Self {
        Chain {
            links: Vec::new(),
            gravity: default_gravity(),
        }
    }
}

impl Chain {
    /// A chain from its JSON form, validated. Errors name their field as
    /// in a problem (`chain.links[1].mass`).
    pub fn from_json(text: &str) -> Result<Chain, FieldError> {
        let chain: Chain = crate::json::parse(text, "chain", "chain")?;
        chain.validate()?;
        Ok(chain)
    }

    /// `n` identical uniform rods.
    pub fn uniform(n: usize, mass: f64, length: f64) -> Self {
        Chain {
            links: vec![Link::rod(mass, length); n],
            gravity: default_gravity(),
        }
    }

    pub fn n(&self) -> usize {
        self.links.len()
    }

    /// Total length: the radius the end effector can reach.
    pub fn reach(&self) -> f64 {
        self.links.iter().map(|l| l.length).sum()
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        let n = self.links.len();
        if n == 0 || n > MAX_LINKS {
            return Err(ModelError::LinkCount {
                got: n,
                max: MAX_LINKS,
            });
        }
        if !self.gravity.is_finite() {
            return Err(ModelError::Gravity(self.gravity));
        }
        for (i, l) in self.links.iter().enumerate() {
            let link = i + 1;
            for (field, value) in [("mass", l.mass), ("length", l.length)] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(ModelError::NonPositive { field, link, value });
                }
            }
            // A point mass on a link (I = 0) is physical; M stays positive
            // definite as long as each link has mass off its joint axis or
            // inertia, which m > 0 and l_c > 0 or I > 0 guarantee.
            if !(l.inertia.is_finite() && l.inertia >= 0.0) {
                return Err(ModelError::Negative {
                    field: "inertia",
                    link,
                    value: l.inertia,
                });
            }
            if !(l.com.is_finite() && l.com >= 0.0 && l.com <= l.length) {
                return Err(ModelError::ComOutsideLink {
                    link,
                    value: l.com,
                    length: l.length,
                });
            }
            if l.inertia == 0.0 && l.com == 0.0 {
                return Err(ModelError::NonPositive {
                    field: "inertia (with the centre of mass on the joint)",
                    link,
                    value: 0.0,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_links_with_field_and_value() {
        let mut c = Chain::uniform(2, 1.0, 1.0);
        c.links[1].mass = -1.0;
        let e = c.validate().unwrap_err();
        assert_eq!(
            e,
            ModelError::NonPositive {
                field: "mass",
                link: 2,
                value: -1.0
            }
        );
        assert!(e.to_string().contains("mass of link 2"));
        let mut c = Chain::uniform(2, 1.0, 1.0);
        c.links[0].length = f64::NAN;
        assert!(matches!(
            c.validate(),
            Err(ModelError::NonPositive {
                field: "length",
                ..
            })
        ));
        let mut c = Chain::uniform(1, 1.0, 1.0);
        c.links[0].inertia = f64::INFINITY;
        assert!(matches!(c.validate(), Err(ModelError::Negative { .. })));
        assert_eq!(
            Chain::uniform(0, 1.0, 1.0).validate(),
            Err(ModelError::LinkCount { got: 0, max: 8 })
        );
        assert_eq!(
            Chain::uniform(9, 1.0, 1.0).validate(),
            Err(ModelError::LinkCount { got: 9, max: 8 })
        );
        assert!(Chain::uniform(8, 1.0, 1.0).validate().is_ok());
    }

    /// A chain's JSON errors name their fields as in a problem.
    #[test]
    fn json_errors_are_paths_under_chain() {
        let mut v = serde_json::to_value(Chain::uniform(2, 1.0, 1.0)).unwrap();
        v["links"][1]["mass"] = serde_json::json!(true);
        let e = Chain::from_json(&v.to_string()).unwrap_err();
        assert_eq!(e.field, "chain.links[1].mass");
        assert_eq!(
            e.message,
            "chain.links[1].mass: expected a number, got true"
        );
        let mut v = serde_json::to_value(Chain::uniform(2, 1.0, 1.0)).unwrap();
        v["gravty"] = serde_json::json!(1.6);
        let e = Chain::from_json(&v.to_string()).unwrap_err();
        assert_eq!(e.field, "chain.gravty");
        assert_eq!(
            e.message,
            "unknown field `chain.gravty`: did you mean `chain.gravity`?"
        );
        let mut v = serde_json::to_value(Chain::uniform(2, 1.0, 1.0)).unwrap();
        v["links"][0]["mass"] = serde_json::json!(-1.0);
        assert_eq!(
            Chain::from_json(&v.to_string()).unwrap_err().field,
            "chain.links[0].mass"
        );
        assert_eq!(Chain::from_json("{").unwrap_err().field, "chain");
    }
}

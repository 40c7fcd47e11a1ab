//! The names limbs have in files and messages. A robot's files name its limbs by its own
//! names (its description's `limbs[].name`: `lf`, `rf`, … for the quadruped), whatever the
//! slot ([`Limb`]) they fill. Writers and readers of a robot's files run inside that robot's
//! [`LimbNames::scope`]; there a [`Limb`] serializes and displays as the robot's name, and
//! reads back from the robot's name or its slot name (`l_hand`, …). Outside any scope the
//! names are the slot names. The KHR-3HV's limbs are named as their slots, so its files are
//! the same either way.

use std::cell::RefCell;
use std::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::Limb;

/// A name for each limb slot, in [`Limb::ALL`] order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LimbNames([String; 4]);

thread_local! {
    /// The names in force on this thread (`None`: the slot names).
    static CURRENT: RefCell<Option<LimbNames>> = const { RefCell::new(None) };
}

impl Default for LimbNames {
    fn default() -> LimbNames {
        LimbNames::slots()
    }
}

impl LimbNames {
    /// The slot names (`l_hand`, `r_hand`, `l_foot`, `r_foot`).
    pub fn slots() -> LimbNames {
        LimbNames(Limb::NAMES.map(String::from))
    }

    /// Names by slot, in [`Limb::ALL`] order.
    pub fn new(names: [String; 4]) -> LimbNames {
        LimbNames(names)
    }

    /// The name of `limb`.
    pub fn name(&self, limb: Limb) -> &str {
        &self.0[limb.index()]
    }

    /// The names, in [`Limb::ALL`] order.
    pub fn all(&self) -> &[String; 4] {
        &self.0
    }

    /// The limb of a name: one of these names first, else a slot name.
    pub fn limb(&self, name: &str) -> Option<Limb> {
        self.0
            .iter()
            .position(|n| n == name)
            .map(|i| Limb::ALL[i])
            .or_else(|| Limb::from_name(name))
    }

    /// The names in force on this thread.
    pub fn current() -> LimbNames {
        CURRENT.with(|c| c.borrow().clone()).unwrap_or_default()
    }

    /// The limb of a name by the names in force on this thread ([`LimbNames::limb`]).
    pub fn lookup(name: &str) -> Option<Limb> {
        CURRENT.with(|c| match &*c.borrow() {
            Some(n) => n.limb(name),
            None => Limb::from_name(name),
        })
    }

    /// `f` on the name of `limb` in force on this thread.
    fn with_current<R>(limb: Limb, f: impl FnOnce(&str) -> R) -> R {
        CURRENT.with(|c| match &*c.borrow() {
            Some(n) => f(n.name(limb)),
            None => f(limb.name()),
        })
    }

    /// Put these names in force on this thread until the returned guard drops (then the
    /// names before it are back).
    #[must_use = "the names are in force only while the guard lives"]
    pub fn scope(&self) -> NamesScope {
        let previous = CURRENT.with(|c| c.replace(Some(self.clone())));
        NamesScope {
            previous,
            _not_send: std::marker::PhantomData,
        }
    }

    /// `f` with these names in force.
    pub fn within<R>(&self, f: impl FnOnce() -> R) -> R {
        let _scope = self.scope();
        f()
    }
}

/// While it lives, a [`LimbNames`] is in force on the thread that made it.
pub struct NamesScope {
    previous: Option<LimbNames>,
    /// The guard belongs to its thread.
    _not_send: std::marker::PhantomData<*const ()>,
}

impl Drop for NamesScope {
    fn drop(&mut self) {
        let previous = self.previous.take();
        CURRENT.with(|c| *c.borrow_mut() = previous);
    }
}

impl Limb {
    /// The limb's name in force on this thread (the robot's in its scope, else the slot's).
    pub fn label(self) -> String {
        LimbNames::with_current(self, str::to_string)
    }
}

impl fmt::Display for Limb {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        LimbNames::with_current(*self, |n| f.write_str(n))
    }
}

impl Serialize for Limb {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        LimbNames::with_current(*self, |n| s.serialize_str(n))
    }
}

impl<'de> Deserialize<'de> for Limb {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Limb, D::Error> {
        struct Name;
        impl Visitor<'_> for Name {
            type Value = Limb;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a limb's name")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Limb, E> {
                LimbNames::lookup(v).ok_or_else(|| {
                    let names = LimbNames::current();
                    let mut known: Vec<&str> = names.all().iter().map(String::as_str).collect();
                    for s in Limb::NAMES {
                        if !known.contains(&s) {
                            known.push(s);
                        }
                    }
                    E::custom(format!(
                        "unknown limb `{v}`, expected one of {}",
                        known.join(", ")
                    ))
                })
            }
        }
        d.deserialize_str(Name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quadruped() -> LimbNames {
        LimbNames::new(["lf", "rf", "lh", "rh"].map(String::from))
    }

    #[test]
    fn a_scope_names_limbs_in_files_and_ends_with_its_guard() {
        assert_eq!(serde_json::to_string(&Limb::LFoot).unwrap(), "\"l_foot\"");
        {
            let _s = quadruped().scope();
            assert_eq!(serde_json::to_string(&Limb::LFoot).unwrap(), "\"lh\"");
            assert_eq!(Limb::RHand.to_string(), "rf");
            let map: std::collections::BTreeMap<Limb, u8> = [(Limb::RFoot, 1)].into();
            assert_eq!(serde_json::to_string(&map).unwrap(), r#"{"rh":1}"#);
            // Both names read back; the robot's first.
            let back: Limb = serde_json::from_str("\"rh\"").unwrap();
            assert_eq!(back, Limb::RFoot);
            let back: Limb = serde_json::from_str("\"r_foot\"").unwrap();
            assert_eq!(back, Limb::RFoot);
            let bad = serde_json::from_str::<Limb>("\"tail\"").unwrap_err();
            assert!(
                bad.to_string()
                    .contains("unknown limb `tail`, expected one of lf, rf, lh, rh, l_hand"),
                "{bad}"
            );
            // Scopes nest.
            LimbNames::slots().within(|| assert_eq!(Limb::RHand.to_string(), "r_hand"));
            assert_eq!(Limb::RHand.label(), "rf");
        }
        assert_eq!(Limb::RHand.to_string(), "r_hand");
        assert_eq!(LimbNames::current(), LimbNames::slots());
    }

    #[test]
    fn a_scope_is_its_threads_own() {
        let _s = quadruped().scope();
        let other = std::thread::spawn(|| Limb::LHand.to_string())
            .join()
            .unwrap();
        assert_eq!(other, "l_hand");
        assert_eq!(Limb::LHand.to_string(), "lf");
    }
}

//! The summary of a run (the simulator's part of `summary.json`), written and read back typed.

use std::fmt;

use climb_robot::{Limb, LimbNames};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The summary of a run (the simulator's part of `summary.json`). A non-finite figure is
/// written as `null` (serde_json's way) and read back as NaN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub scene: String,
    #[serde(deserialize_with = "f64_or_nan")]
    pub sim_time_s: f64,
    pub steps: u64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub dt_s: f64,
    pub substeps: usize,
    /// Wall time of the simulation, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub wall_time_s: f64,
    /// Wall time per simulated second, ms.
    #[serde(deserialize_with = "f64_or_nan")]
    pub ms_per_sim_s: f64,
    pub fell: bool,
    /// Why the run ended early, if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_reason: Option<String>,
    /// Largest |setpoint − position| over all joints and samples, rad.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_tracking_error_rad: f64,
    /// Largest share of a servo's torque–speed line it used: |applied torque| / available
    /// torque at the joint's speed (see `SimState::torque_fraction`); ≤ 1 by construction,
    /// 1 when a servo saturated.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_torque_fraction: f64,
    /// Largest |commanded torque| / available torque, before the clamp
    /// (`SimState::demand_fraction`): above 1 the PD law asked for more than the motor had.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_demand_fraction: f64,
    /// Simulated time during which at least one servo was saturated (demand above 1), s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub saturated_s: f64,
    /// Largest CoG distance from its start, m.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_cog_drift_m: f64,
    /// Grips holding at the end, limb → hold.
    pub final_grips: FinalGrips,
    pub events: usize,
    /// Re-plans from the simulated state that were replayed ([`Replayer::replan`]; 0 in an
    /// open-loop run). A `replan` event that says "no re-plan" is not counted.
    ///
    /// [`Replayer::replan`]: crate::Replayer::replan
    pub replans: usize,
}

/// A number of `summary.json`, where serde_json writes NaN and the infinities as `null`:
/// `null` reads back as NaN.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The hold each limb grips at the end of a run, if any (indexed by [`Limb::index`]). In
/// `summary.json` it is an object of limb name → hold (the names in force,
/// [`LimbNames::scope`]), in name order (`l_foot`, `l_hand`, `r_foot`, `r_hand` for the
/// KHR-3HV), a limb gripping nothing left out.
#[derive(Clone, Default, PartialEq, Eq)]
pub struct FinalGrips([Option<String>; 4]);

/// A limb to look up in [`FinalGrips`]: a [`Limb`], or its name (`"r_hand"`: a slot's name or
/// one in force).
pub trait LimbKey {
    /// The limb, `None` for a name that is no limb's.
    fn limb(&self) -> Option<Limb>;
}

impl LimbKey for Limb {
    fn limb(&self) -> Option<Limb> {
        Some(*self)
    }
}

impl LimbKey for &str {
    fn limb(&self) -> Option<Limb> {
        LimbNames::lookup(self)
    }
}

impl FinalGrips {
    /// The grips, indexed by [`Limb::index`].
    pub fn new(holds: [Option<String>; 4]) -> FinalGrips {
        FinalGrips(holds)
    }

    /// The hold `limb` grips (a [`Limb`] or its name), if any.
    pub fn get(&self, limb: impl LimbKey) -> Option<&String> {
        self.0[limb.limb()?.index()].as_ref()
    }

    /// Each limb gripping a hold, with the hold, in the file's order (by the limb names in
    /// force).
    pub fn iter(&self) -> impl Iterator<Item = (Limb, &String)> {
        let names = LimbNames::current();
        let mut order = Limb::ALL;
        order.sort_by(|a, b| names.name(*a).cmp(names.name(*b)));
        order
            .into_iter()
            .filter_map(|l| self.0[l.index()].as_ref().map(|h| (l, h)))
    }

    /// How many limbs grip a hold.
    pub fn len(&self) -> usize {
        self.0.iter().flatten().count()
    }

    /// Whether no limb grips a hold.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// As the map of limb name → hold it is in the file.
impl fmt::Debug for FinalGrips {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_map()
            .entries(self.iter().map(|(l, h)| (l.label(), h)))
            .finish()
    }
}

impl Serialize for FinalGrips {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.len()))?;
        for (l, h) in self.iter() {
            map.serialize_entry(&l, h)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for FinalGrips {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<FinalGrips, D::Error> {
        let map = std::collections::BTreeMap::<Limb, String>::deserialize(d)?;
        let mut grips = FinalGrips::default();
        for (limb, hold) in map {
            grips.0[limb.index()] = Some(hold);
        }
        Ok(grips)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_order_is_by_name_and_a_robots_names_read_back() {
        let g = FinalGrips::new(["H1", "H2", "H3", "H4"].map(|h| Some(h.to_string())));
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(
            json,
            r#"{"l_foot":"H3","l_hand":"H1","r_foot":"H4","r_hand":"H2"}"#
        );
        let quadruped = LimbNames::new(["lf", "rf", "lh", "rh"].map(String::from));
        let _names = quadruped.scope();
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(json, r#"{"lf":"H1","lh":"H3","rf":"H2","rh":"H4"}"#);
        let back: FinalGrips = serde_json::from_str(&json).unwrap();
        assert_eq!(back, g);
        assert_eq!(back.get("rh").map(String::as_str), Some("H4"));
        assert_eq!(back.get("r_foot").map(String::as_str), Some("H4"));
        let slots: FinalGrips = serde_json::from_str(r#"{"l_hand":"H1"}"#).unwrap();
        assert_eq!(slots.get(Limb::LHand).map(String::as_str), Some("H1"));
    }

    #[test]
    fn final_grips_round_trip_as_a_map_by_name() {
        let g = FinalGrips::new([
            Some("H8".into()),
            Some("H18".into()),
            None,
            Some("H29".into()),
        ]);
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(json, r#"{"l_hand":"H8","r_foot":"H29","r_hand":"H18"}"#);
        assert_eq!(
            format!("{g:?}"),
            r#"{"l_hand": "H8", "r_foot": "H29", "r_hand": "H18"}"#
        );
        let back: FinalGrips = serde_json::from_str(&json).unwrap();
        assert_eq!(back, g);
        assert_eq!(back.get(Limb::RHand).map(String::as_str), Some("H18"));
        assert_eq!(back.get("l_hand").map(String::as_str), Some("H8"));
        assert_eq!(back.get("l_foot"), None);
        assert_eq!(back.get("tail"), None);
        assert_eq!(back.len(), 3);
        let bad = serde_json::from_str::<FinalGrips>(r#"{"tail":"H1"}"#).unwrap_err();
        assert!(bad.to_string().contains("unknown limb `tail`"), "{bad}");
    }

    #[test]
    fn a_nan_figure_is_written_null_and_read_back_nan() {
        #[derive(Serialize, Deserialize)]
        struct F(#[serde(deserialize_with = "f64_or_nan")] f64);
        let json = serde_json::to_string(&F(f64::NAN)).unwrap();
        assert_eq!(json, "null");
        assert!(serde_json::from_str::<F>(&json).unwrap().0.is_nan());
        assert_eq!(serde_json::from_str::<F>("1.5").unwrap().0, 1.5);
    }
}

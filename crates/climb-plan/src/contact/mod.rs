//! A multi-step contact planner over stances (Bretl et al., "Motion planning of multi-limbed
//! robots subject to equilibrium constraints"; `shared/notes/planning-beyond.md`).
//!
//! - A **stance** assigns the four limbs (`l_hand, r_hand, l_foot, r_foot`) to four distinct
//!   holds; neighbouring stances differ in one limb (a 4 → 3 → 4 contact move).
//! - **Search**: weighted A* from a start stance on the lowest holds to any stance with a hand
//!   on a top-row hold ([`top_row`]), with the height heuristic "remaining height of the
//!   highest hand over the largest hand gain of one move". Neighbours are generated with cheap
//!   geometric prefilters only (reach discs from the shoulders and hips, hands above feet, left
//!   and right not crossed); the whole-body stance and the move to it are checked lazily, when
//!   the search pops the neighbour, and cached by stance and by move. A wall with no climb
//!   at the robot's upper-lower span is searched again at its relaxed span (both in its
//!   climbing description's `[planning]`, [`climb_robot::PlanningScale`]).
//! - **Stance feasibility** ([`Checker`]): whole-body IK over the floating base — the base
//!   placed at seeds in front of the holds (nearest the wall first: the description's
//!   `base_distances_m`, `base_rises_m`, `base_sides_m`) and all four limbs solved there by `climb_model::ik::solve_stance`,
//!   pulled toward the posture the simulator holds with little torque. (The solver's own free
//!   base drifts to 0.11 m off the rings, where the shoulders need 0.74–0.94 of their limit;
//!   the seeds near the wall give 0.16–0.55.) Then the simulator's own contact model: the gravity compensation's weight
//!   split (weighted least-norm forces, hands weight 1, feet 0.25, the moving limb's share
//!   ramped to zero) must keep every hook's force inside a cone about +z narrower than the
//!   simulator's, every grip force below the break limit with a margin, every servo torque
//!   `τ = G − ΣJᵀf` inside the torque–speed line at the planned speed with a margin, and every
//!   link that is not gripping clear of the wall face. The numbers are one [`ContactRules`].
//! - **Move feasibility**: the motion itself — shift (four contacts, the body moves so the
//!   moving limb can be unloaded), unload, release, back off the ring, swing clear of the wall,
//!   approach, grip, load, settle — is generated and every sample is checked with the same
//!   tests on the contacts that hold at that moment. The accepted motion is the one emitted.
//! - **Output** ([`ContactPlan`]): the stances, one joint trajectory (waypoints every ≤ 0.1 s,
//!   grip and release events) and the start pose; or a [`ContactFailure`] naming the highest
//!   stance reached and, for the limb and hold that blocked it, the test that failed.

mod checker;
mod moves;
mod outcome;
mod rules;
mod search;

pub use checker::*;
pub use moves::*;
pub use outcome::*;
pub use rules::*;
pub use search::*;

#[cfg(test)]
mod tests;

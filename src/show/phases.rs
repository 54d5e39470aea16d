//! Where a show's time goes, phase by phase: the assignments, the rest of the planning
//! (timings, keeping drones apart), the plan's safety check, setting up the flight (graph,
//! world, backend), the flight with its monitoring, and writing the outputs. `show` and
//! `validate` print it and write `phases.json`.

use crate::error::Result;
use std::path::Path;

/// Wall-clock seconds of each phase (None: the command has no such phase).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Phases {
    /// Building the scenes' formations (sampling, image and text sources), s.
    pub formation_s: f64,
    /// Optimal assignments, all transitions, s.
    pub assignment_s: f64,
    /// Closest-approach checks of the transitions (CAPT and the collision-free planner), s.
    pub closest_approach_s: f64,
    /// The rest of planning (timings, the takeoff grid, keyframes), s.
    pub planning_other_s: f64,
    /// The plan's safety report, s.
    pub plan_check_s: f64,
    /// Scenario and backend set-up, s.
    pub setup_s: Option<f64>,
    /// The flight, its monitoring and frames, s.
    pub flight_s: Option<f64>,
    /// Metrics, reports, trajectories, s.
    pub export_s: Option<f64>,
    /// Everything from reading the file to the last output, s.
    pub total_s: f64,
}

impl Phases {
    /// The planning phases of `plan`, with the check's time.
    pub fn of_plan(plan: &super::plan::Plan, plan_check_s: f64) -> Self {
        let assignment_s = plan.assignment_s;
        let closest_approach_s: f64 = plan.scenes.iter().map(|s| s.closest_approach_s).sum();
        Self {
            formation_s: plan.formation_s,
            assignment_s,
            closest_approach_s,
            planning_other_s: (plan.seconds - assignment_s - closest_approach_s - plan.formation_s)
                .max(0.0),
            plan_check_s,
            ..Default::default()
        }
    }

    /// One line for the terminal.
    pub fn line(&self) -> String {
        let mut s = format!(
            "phases: formations {:.2} s, assignment {:.2} s, closest approach {:.2} s, other planning {:.2} s, plan check {:.2} s",
            self.formation_s,
            self.assignment_s,
            self.closest_approach_s,
            self.planning_other_s,
            self.plan_check_s
        );
        for (name, v) in [
            ("set-up", self.setup_s),
            ("flight", self.flight_s),
            ("export", self.export_s),
        ] {
            if let Some(v) = v {
                s += &format!(", {name} {v:.2} s");
            }
        }
        s + &format!("; total {:.2} s", self.total_s)
    }

    /// Writes `dir/phases.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("phases serialise");
        crate::io::write_atomic(&dir.join("phases.json"), text.as_bytes())
    }
}

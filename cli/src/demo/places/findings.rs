//! What the place trials show, in sentences and tables from their numbers:
//! the bar, and where and why each model fails.

use super::*;

/// The success bar of the issue: at offsets up to the demonstrated
/// radius, a TP model should succeed for at least this share of partners.
pub const BAR: f64 = 0.9;

/// The 1-SD spread of the TP model's grasp state along x and y (m), in the
/// base frame (frame 0) and the partner's (frame 1), and the share of the
/// way the product leans toward the base frame's mean (`s_p^2 / (s_p^2 +
/// s_b^2)`, averaged over x and y).
pub fn grasp_state_spread(exp: &PlacesExperiment) -> Option<([f64; 2], [f64; 2], f64)> {
    let g = exp.tp.model.emissions().get(exp.tp_grasp_state)?;
    let sd = |j: usize| -> Option<[f64; 2]> {
        let c = g.frames().get(j)?.cov();
        Some([c[(0, 0)].sqrt(), c[(1, 1)].sqrt()])
    };
    let (b, p) = (sd(0)?, sd(1)?);
    let lean = (0..2)
        .map(|k| p[k] * p[k] / (p[k] * p[k] + b[k] * b[k]))
        .sum::<f64>()
        / 2.0;
    Some((b, p, lean))
}

/// `k / n` as a percentage with its 95 % Wilson interval: `85 % [64, 95] of 20`.
fn rate_ci(k: usize, n: usize) -> String {
    let [lo, hi] = wilson(k, n);
    format!(
        "{:.0} % [{:.0}, {:.0}] of {n}",
        100.0 * k as f64 / n.max(1) as f64,
        100.0 * lo,
        100.0 * hi
    )
}

impl PlacesResults {
    /// What the trials show, in sentences from the numbers: the bar of the
    /// issue, and where and why each model fails.
    pub fn findings(&self) -> Vec<String> {
        let pooled: Vec<(usize, usize)> = (0..MODELS.len())
            .map(|m| self.pooled(m, DEMO_RADIUS))
            .collect();
        vec![
            self.bar_finding(&pooled),
            self.base_finding(),
            self.tp_start_finding(),
            self.tp_follow_finding(&pooled),
        ]
    }

    /// Whether the bar is met, and every model's pooled rate.
    fn bar_finding(&self, pooled: &[(usize, usize)]) -> String {
        let (k, n) = pooled[0];
        let met = n > 0 && k as f64 >= BAR * n as f64;
        format!(
            "**The bar** (at offsets up to the demonstrated {:.0} cm, the TP-ADHSMM succeeds for at least {:.0} % of partners): **{}**. TP-ADHSMM with the frames at the start {}; with the partner frame following the hand {}; base-frame ADHSMM {} (offsets 0-{:.0} cm pooled).",
            100.0 * DEMO_RADIUS,
            100.0 * BAR,
            if met { "met" } else { "missed" },
            rate_ci(pooled[0].0, pooled[0].1),
            rate_ci(pooled[1].0, pooled[1].1),
            rate_ci(pooled[2].0, pooled[2].1),
            100.0 * DEMO_RADIUS
        )
    }

    /// Model `m`'s success rate at every offset: `0 cm 100 %, ...`.
    fn by_offset(&self, m: usize) -> String {
        OFFSETS
            .iter()
            .filter_map(|&o| self.get(o, m))
            .map(|s| format!("{:.0} cm {:.0} %", 100.0 * s.offset, 100.0 * s.rate()))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Model `m`'s mean closest approach of its plan (cm) at every offset.
    fn plans(&self, m: usize) -> String {
        OFFSETS
            .iter()
            .filter_map(|&o| self.get(o, m))
            .map(|s| format!("{:.1}", 100.0 * s.plan_mean))
            .collect::<Vec<_>>()
            .join(" / ")
    }

    /// Model `m`'s failures by kind, over every offset.
    fn failures(&self, m: usize) -> String {
        let (mut off, mut missed, mut nd) = (0, 0, 0);
        for s in self.stats.iter().filter(|s| s.model == m) {
            off += s.planned_off;
            missed += s.missed;
            nd += s.not_delivered;
        }
        format!("{off} planned off, {missed} missed, {nd} not delivered")
    }

    /// The demonstrations' mean `grasp_gaps[k]` (m).
    fn mean_grasp_gap(&self, k: usize) -> f64 {
        let demos = &self.exp.demos;
        demos.iter().map(|d| d.grasp_gaps[k]).sum::<f64>() / demos.len().max(1) as f64
    }

    /// Where the base-frame model plans, and how it fails.
    fn base_finding(&self) -> String {
        format!(
            "**The base-frame ADHSMM** plans the handover where the demonstrations' hands were on average (the nominal place): {}. Its plan's closest approach to the offered hand by offset: {} cm at {} cm ({}).",
            self.by_offset(2),
            self.plans(2),
            OFFSETS.iter().map(|o| format!("{:.0}", 100.0 * o)).collect::<Vec<_>>().join(" / "),
            self.failures(2)
        )
    }

    /// Where the TP model with the frames at the start fails: how far its
    /// failed plans stopped, and the partners moved toward the robot.
    fn tp_start_failures(&self) -> String {
        let demos = &self.exp.demos;
        let failed: Vec<f64> = self
            .runs
            .iter()
            .filter(|r| r.model == 0 && !succeeded(&r.outcome))
            .map(|r| r.plan_closest)
            .collect();
        // Failures of partners who came toward the robot (x decreases),
        // of those partners, away from the offset 0.
        let toward = |r: &&PlaceRun| r.partner.offset > 0.0 && r.partner.direction.cos() < 0.0;
        let tp_moved = || {
            self.runs
                .iter()
                .filter(|r| r.model == 0 && r.partner.offset > 0.0)
        };
        let (near_failed, near_all, moved_failed) = (
            tp_moved()
                .filter(toward)
                .filter(|r| !succeeded(&r.outcome))
                .count(),
            tp_moved().filter(toward).count(),
            tp_moved().filter(|r| !succeeded(&r.outcome)).count(),
        );
        // The demonstrations' gripper-to-handover-point gap at the places
        // moved toward the robot (or away).
        let place_gap = |toward: bool| {
            let mine: Vec<f64> = demos
                .iter()
                .filter(|d| (DEMO_DIRECTIONS[d.place].cos() < 0.0) == toward)
                .map(|d| d.grasp_gaps[1])
                .collect();
            mine.iter().sum::<f64>() / mine.len().max(1) as f64
        };
        if failed.is_empty() {
            "It has no failures.".to_string()
        } else {
            format!(
                "Its failures ({}) are plans that stopped {:.1} cm from the hand on average. Of the {moved_failed} at offsets above 0, {near_failed} are partners whose handover point moved toward the robot ({near_all} of the partners there): in the demonstrations at the two places moved toward the robot the gripper was {:.1} cm from the point where the hand would stop when the object passed, against {:.1} cm at the two moved away{}.",
                self.failures(0),
                100.0 * failed.iter().sum::<f64>() / failed.len() as f64,
                100.0 * place_gap(true),
                100.0 * place_gap(false),
                if (place_gap(true) - place_gap(false)).abs() > 0.01 {
                    ", so the partner's frame alone does not fix where the object passes"
                } else {
                    ""
                }
            )
        }
    }

    /// How the TP model with the frames at the start fails, and why.
    fn tp_start_finding(&self) -> String {
        let h = &self.exp.teacher.human;
        let jitter = h.location_jitter.hypot(h.start_spread.x);
        let spread = grasp_state_spread(&self.exp).map_or(String::new(), |(b, p, lean)| {
            format!(
                " The grasp state (state {}) spans the end of the approach: its 1-SD spread in x, y is {:.1}, {:.1} cm in the partner's frame against {:.1}, {:.1} cm in the base frame, so the product leans {:.0} % of the way toward the base frame's mean, {:.1} cm for a hand {:.0} cm away.",
                self.exp.tp_grasp_state + 1,
                100.0 * p[0],
                100.0 * p[1],
                100.0 * b[0],
                100.0 * b[1],
                100.0 * lean,
                100.0 * lean * DEMO_RADIUS,
                100.0 * DEMO_RADIUS
            )
        });
        // How far inside (or beyond) the grasp distance model `m`'s plan
        // came at the demonstrated radius, on average.
        let margin = |m: usize| {
            let inside = self
                .get(DEMO_RADIUS, m)
                .map_or(0.0, |s| h.grasp_distance - s.plan_mean);
            format!(
                "{:.1} cm {} the {:.0} cm the object needs at the demonstrated radius",
                100.0 * inside.abs(),
                if inside >= 0.0 { "inside" } else { "beyond" },
                100.0 * h.grasp_distance
            )
        };
        let why = self.tp_start_failures();
        format!(
            "**The TP-ADHSMM, frames at the start**, moves the handover with the partner: {}. Its plan's closest approach to the offered hand is {} cm by offset, {}. {why}{spread} The partner's own handover point also varies by {:.1} cm (1 SD per axis) about where their start predicts, which no frame seen at the start can know.",
            self.by_offset(0),
            self.plans(0),
            margin(0),
            100.0 * jitter
        )
    }

    /// The TP model whose partner frame follows the hand, against the one
    /// with the frames at the start.
    fn tp_follow_finding(&self, pooled: &[(usize, usize)]) -> String {
        let h = &self.exp.teacher.human;
        let gap = |k: usize| self.mean_grasp_gap(k);
        let (start, follow) = (pooled[0].0, pooled[1].0);
        let compared = match follow.cmp(&start) {
            std::cmp::Ordering::Greater => "more partners than",
            std::cmp::Ordering::Less => "fewer partners than",
            std::cmp::Ordering::Equal => "as many partners as",
        };
        format!(
            "**The TP-ADHSMM whose partner frame follows the hand** (updated every 0.04 s from motion capture until the object passes): {}. It reproduces where the gripper was relative to the moving hand in the demonstrations, {:.1} cm from it at the last row before the object passed; its plan's closest approach to the offered hand is {} cm by offset ({}). Up to the demonstrated radius it succeeds for {compared} the frame seen at the start ({follow} against {start}). When the object passed in the demonstrations, the hand was {:.1} cm from where it would stop and the gripper {:.1} cm from that point (means){}.",
            self.by_offset(1),
            100.0 * gap(0),
            self.plans(1),
            self.failures(1),
            100.0 * gap(2),
            100.0 * gap(1),
            if gap(0).max(gap(1)) < 0.5 * h.grasp_distance {
                ": either frame holds the gripper well inside the grasp distance"
            } else {
                ""
            }
        )
    }

    /// `report.md`'s section.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let per = self.stats.first().map_or(0, |s| s.n);
        md.push_str("\n## Partners at other places: a task-parameterised handover (beyond the paper, its section 5)\n\n");
        md.push_str(&format!(
            "Partners stand at other places: their handover point moved in the horizontal plane and the partner turned to face the robot (their start and rest place turned with them). Demonstrations: the paper's collaborator at {} places, the handover point moved {:.0} cm along the diagonals, at the three paces ({} demonstrations). Two task frames: the robot's base and the partner's as motion capture sees it at the start (origin: the first hand position seen; axes: the partner's bearing about the vertical, read with a {:.1}-degree error). Models, all K = {}, `nb_deriv` = 2, the handover's fit options: the TP-ADHSMM (a Gaussian per state and frame, durations on the hand seen from the partner's frame), the same with the partner frame following the hand seen by motion capture until the object passes, and the base-frame ADHSMM (durations on the 3-D hand), fitted on the same demonstrations. Trial partners: medium pace, the handover point moved by the offset in a direction drawn uniformly, {per} per offset, the same partners for every model. Success as in the handover; *planned off*: the robot's reference never came within the grasp distance of the point where the hand offered the object; *missed*: it did, the gripper did not.\n\n",
            DEMO_DIRECTIONS.len(),
            100.0 * DEMO_RADIUS,
            self.exp.demos.len(),
            BEARING_NOISE.to_degrees(),
            handover::STATES
        ));
        md.push_str("| offset (cm) | model | success [95 % CI] | closest approach mean / max (m) | plan's closest approach (m) | planned off / missed / not delivered |\n|---|---|---|---|---|---|\n");
        for s in &self.stats {
            md.push_str(&format!(
                "| {:.0} | {} | {} | {:.3} / {:.3} | {:.3} | {} / {} / {} |\n",
                100.0 * s.offset,
                MODELS[s.model],
                rate_ci(s.successes, s.n),
                s.closest_mean,
                s.closest_max,
                s.plan_mean,
                s.planned_off,
                s.missed,
                s.not_delivered
            ));
        }
        md.push('\n');
        for f in self.findings() {
            md.push_str(&format!("- {f}\n"));
        }
        md
    }

    /// `report.json`'s `place_trials`: every offset x model, and the bar.
    pub fn json(&self) -> Value {
        let pooled = |m: usize| {
            let (k, n) = self.pooled(m, DEMO_RADIUS);
            json!({"model": MODELS[m], "successes": k, "partners": n,
                   "success_rate": k as f64 / n.max(1) as f64, "success_ci95": wilson(k, n)})
        };
        let (k, n) = self.pooled(0, DEMO_RADIUS);
        json!({
            "demonstrated_radius_m": DEMO_RADIUS,
            "bar": BAR,
            "bar_met": n > 0 && k as f64 >= BAR * n as f64,
            "pooled_up_to_demonstrated": (0..MODELS.len()).map(pooled).collect::<Vec<_>>(),
            "stats": self.stats.iter().map(PlaceStats::json).collect::<Vec<_>>(),
        })
    }

    /// The lines `adhsmm demo` prints.
    pub fn console(&self) -> String {
        let mut out = String::from(
            "\nPartners at other places (beyond the paper), success [95 % CI] by offset of the handover point:\n",
        );
        out.push_str(&format!("  {:<8} {}\n", "offset", MODELS.join(" | ")));
        for &o in &OFFSETS {
            let cells: Vec<String> = (0..MODELS.len())
                .map(|m| {
                    let r = self.get(o, m).map_or("-".into(), |s| {
                        let [lo, hi] = wilson(s.successes, s.n);
                        format!(
                            "{:.0} % [{:.0}, {:.0}]",
                            100.0 * s.rate(),
                            100.0 * lo,
                            100.0 * hi
                        )
                    });
                    format!("{r:>w$}", w = MODELS[m].len())
                })
                .collect();
            out.push_str(&format!(
                "  {:<8} {}\n",
                format!("{:.0} cm", 100.0 * o),
                cells.join(" | ")
            ));
        }
        out
    }
}

//! Which gait the CPG was in over a simulation: the gait its `gait_active` output named at each frame
//! ([`cosim::Frame::gait`]), as segments, and the moments it switched. `simulate` prints them and the replay
//! page draws them above the gait diagram.

use cosim::Frame;
use fmi_import::ModelDescription;

/// The gaits of a simulation, as the CPG reported them (nothing if the FMU has no `gait_active` output).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GaitTimeline {
    /// `(start time, gait value)`, one per gait held, in time order.
    segments: Vec<(f64, i32)>,
    /// Time of the last frame seen.
    end: f64,
}

impl GaitTimeline {
    /// Takes one frame: a new segment when the gait differs from the last one's.
    pub fn observe(&mut self, f: &Frame) {
        self.end = f.time;
        if let Some(g) = f.gait
            && self.segments.last().is_none_or(|&(_, last)| last != g)
        {
            self.segments.push((f.time, g));
        }
    }

    /// `(start, end, gait value)` of each segment.
    pub fn segments(&self) -> Vec<(f64, f64, i32)> {
        self.segments
            .iter()
            .enumerate()
            .map(|(i, &(start, g))| {
                let end = self.segments.get(i + 1).map_or(self.end, |s| s.0);
                (start, end, g)
            })
            .collect()
    }

    /// `(time, from, to)` of each switch.
    pub fn transitions(&self) -> Vec<(f64, i32, i32)> {
        self.segments
            .windows(2)
            .map(|w| (w[1].0, w[0].1, w[1].1))
            .collect()
    }

    /// Whether the CPG reported a gait at all.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }
}

/// The names of the gait values of the FMU's `gait_active` output (its Enumeration items), for labels.
#[derive(Debug, Clone, Default)]
pub struct GaitNames(Vec<(i32, String)>);

impl GaitNames {
    /// The items of `gait_active`'s type in `md` (none if the FMU has no such output).
    pub fn of(md: &ModelDescription) -> GaitNames {
        GaitNames(
            md.variable(cosim::GAIT_OUTPUT)
                .map(|v| {
                    md.enumeration_items(v)
                        .iter()
                        .map(|i| (i.value, i.name.clone()))
                        .collect()
                })
                .unwrap_or_default(),
        )
    }

    /// The name of gait value `g` ("gait 7" if the type does not name it).
    pub fn name(&self, g: i32) -> String {
        self.0
            .iter()
            .find(|(v, _)| *v == g)
            .map_or_else(|| format!("gait {g}"), |(_, n)| n.clone())
    }

    /// `(value, name)` of every named gait.
    pub fn all(&self) -> &[(i32, String)] {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_and_switches_follow_the_reported_gait() {
        let plant = plant::Plant::new(plant::PlantConfig::default()).unwrap();
        let (targets, sensors, angles) = (
            plant::JointTargets::default(),
            plant.sense(),
            plant.joint_angles(),
        );
        let mut timeline = GaitTimeline::default();
        for (k, gait) in [1, 1, 2, 2, 2, 1].into_iter().enumerate() {
            timeline.observe(&Frame {
                time: k as f64,
                targets: &targets,
                sensors: &sensors,
                angles: &angles,
                stance: None,
                gait: Some(gait),
                plant: &plant,
            });
        }
        assert_eq!(
            timeline.segments(),
            [(0.0, 2.0, 1), (2.0, 5.0, 2), (5.0, 5.0, 1)]
        );
        assert_eq!(timeline.transitions(), [(2.0, 1, 2), (5.0, 2, 1)]);
        let names = GaitNames(vec![(1, "walk".into()), (2, "trot".into())]);
        assert_eq!(
            (names.name(2), names.name(9)),
            ("trot".into(), "gait 9".into())
        );
    }
}

//! The points of a sensitivity sweep: `--sweep KEY=V1,V2,...` names a configuration key and its
//! values; several keys give their grid, or, with `--each`, each key varied alone from the
//! configuration. A point is a list of `key=value` overrides laid over the configuration.

use super::StudyError;

/// One swept key and its values, as written (TOML values: numbers, booleans, quoted strings or
/// bare words).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<String>,
}

impl std::str::FromStr for Axis {
    type Err = StudyError;
    fn from_str(s: &str) -> Result<Self, StudyError> {
        let (key, values) = s.split_once('=').ok_or_else(|| StudyError::SweepForm { arg: s.to_string() })?;
        let key = key.trim().to_string();
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
        if key.is_empty() || values.iter().any(String::is_empty) {
            return Err(StudyError::SweepEmpty { arg: s.to_string() });
        }
        Ok(Self { key, values })
    }
}

/// How several axes combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Every combination of the axes' values.
    Grid,
    /// Each axis alone, the other keys as configured.
    Each,
}

/// One point: the overrides of the swept keys, in the axes' order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Point {
    pub values: Vec<(String, String)>,
}

impl Point {
    /// The `key=value` overrides of the point.
    pub fn overrides(&self) -> Vec<String> {
        self.values.iter().map(|(k, v)| format!("{k}={v}")).collect()
    }

    /// `key=value, key=value`, or `configured` for the point with no override.
    pub fn label(&self) -> String {
        if self.values.is_empty() { "configured".into() } else { self.overrides().join(", ") }
    }

    /// The value of `key` at this point, if the point sets it.
    pub fn value(&self, key: &str) -> Option<&str> {
        self.values.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// The points of `axes` laid out as `layout`; no axis gives the one configured point.
pub fn points(axes: &[Axis], layout: Layout) -> Result<Vec<Point>, StudyError> {
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == a.key) {
            return Err(StudyError::SweptTwice { key: a.key.clone() });
        }
    }
    let mut points = vec![Point::default()];
    match layout {
        Layout::Grid => {
            for axis in axes {
                points = points
                    .iter()
                    .flat_map(|p| {
                        axis.values.iter().map(move |v| {
                            let mut q = p.clone();
                            q.values.push((axis.key.clone(), v.clone()));
                            q
                        })
                    })
                    .collect();
            }
        }
        Layout::Each if !axes.is_empty() => {
            points = axes
                .iter()
                .flat_map(|a| a.values.iter().map(|v| Point { values: vec![(a.key.clone(), v.clone())] }))
                .collect();
        }
        Layout::Each => {}
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(s: &str) -> Axis {
        s.parse().unwrap()
    }

    #[test]
    fn a_grid_and_each_key_alone() {
        let axes = [axis("a=1,2"), axis("b=x, y,z")];
        let grid = points(&axes, Layout::Grid).unwrap();
        assert_eq!(grid.len(), 6);
        assert_eq!(grid[0].overrides(), ["a=1", "b=x"]);
        assert_eq!(grid[5].label(), "a=2, b=z");
        let each = points(&axes, Layout::Each).unwrap();
        let labels: Vec<String> = each.iter().map(Point::label).collect();
        assert_eq!(labels, ["a=1", "a=2", "b=x", "b=y", "b=z"]);
        assert_eq!(each[3].value("b"), Some("y"));
        assert_eq!(points(&[], Layout::Grid).unwrap(), [Point::default()]);
        assert_eq!(points(&[], Layout::Each).unwrap()[0].label(), "configured");
    }

    #[test]
    fn bad_sweeps_are_refused_with_the_form_expected() {
        assert!("rate".parse::<Axis>().unwrap_err().to_string().contains("KEY=V1,V2"));
        assert!("a=1,,2".parse::<Axis>().is_err());
        assert!("=1".parse::<Axis>().is_err());
        assert!(
            points(&[axis("a=1"), axis("a=2")], Layout::Grid).unwrap_err().to_string().contains("a twice")
        );
    }
}

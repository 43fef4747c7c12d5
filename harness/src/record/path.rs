//! Plot paths: `GROUP.PORT[INDEX]`, as Foxglove and Lichtblick write them
//! (`/tick.plant.q[0]`: topic `/tick`, its field `plant`, that message's
//! field `q`, its element 0).

use models::port::Layout;

use super::topics;

/// One element of a recorded vector signal, e.g. `/tick.plant.q[0]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SignalPath {
    /// The signal group: the topic and the field that hold the port
    /// (`/tick.plant`).
    pub group: String,
    /// The port (`q`).
    pub port: String,
    /// The element (`0`).
    pub index: usize,
}

impl SignalPath {
    /// Parses `GROUP.PORT[INDEX]`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("`{text}` is not of the form GROUP.PORT[INDEX]");
        let (group, field) = text.rsplit_once('.').ok_or_else(bad)?;
        let (port, index) = field
            .strip_suffix(']')
            .and_then(|f| f.split_once('['))
            .ok_or_else(bad)?;
        if !group.starts_with('/') || port.is_empty() {
            return Err(bad());
        }
        Ok(SignalPath {
            group: group.to_string(),
            port: port.to_string(),
            index: index.parse().map_err(|_| bad())?,
        })
    }

    /// Checks that the path names an element of one of the recorded
    /// `groups` (name and layout).
    pub fn check(&self, groups: &[(&str, Layout)]) -> Result<(), String> {
        let Some((_, layout)) = groups.iter().find(|(g, _)| *g == self.group) else {
            let names: Vec<&str> = groups.iter().map(|(g, _)| *g).collect();
            let renamed = topics::LEGACY
                .iter()
                .position(|legacy| *legacy == self.group)
                .map(|k| {
                    format!(
                        "; `{}` is the topic of recordings with a topic per group: this group is `{}`",
                        self.group,
                        topics::FRAME[k]
                    )
                })
                .unwrap_or_default();
            return Err(format!(
                "no recorded signal group `{}` (there are {}){renamed}",
                self.group,
                names.join(", ")
            ));
        };
        let Some(port) = layout.port(&self.port) else {
            let names: Vec<&str> = layout.ports().iter().map(|p| p.name).collect();
            return Err(format!(
                "`{}` has no port `{}` (it has {})",
                self.group,
                self.port,
                names.join(", ")
            ));
        };
        if self.index >= port.len {
            return Err(format!(
                "`{}.{}` has {} element(s), index {} is out of range",
                self.group, self.port, port.len, self.index
            ));
        }
        Ok(())
    }
}

impl std::fmt::Display for SignalPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}[{}]", self.group, self.port, self.index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_paths_parse_and_print_back() {
        let p = SignalPath::parse("/tick.plant.q[2]").unwrap();
        assert_eq!(
            (p.group.as_str(), p.port.as_str(), p.index),
            ("/tick.plant", "q", 2)
        );
        assert_eq!(p.to_string(), "/tick.plant.q[2]");
        for bad in ["plant.q[0]", "/tick.plant.q", "/tick.plant.q[x]", "/tick"] {
            assert!(SignalPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_path_of_a_topic_per_group_is_refused_with_the_groups_name() {
        let layout = Layout::new(vec![models::port::Port::new("q", "rad", 2, "")]);
        let groups = [(topics::PLANT, layout)];
        let old = SignalPath::parse("/plant/state.q[0]").unwrap();
        assert_eq!(
            old.check(&groups).unwrap_err(),
            "no recorded signal group `/plant/state` (there are /tick.plant); `/plant/state` is \
             the topic of recordings with a topic per group: this group is `/tick.plant`"
        );
        let new = SignalPath::parse("/tick.plant.q[1]").unwrap();
        assert_eq!(new.check(&groups), Ok(()));
        let out_of_range = SignalPath::parse("/tick.plant.q[2]").unwrap();
        assert_eq!(
            out_of_range.check(&groups).unwrap_err(),
            "`/tick.plant.q` has 2 element(s), index 2 is out of range"
        );
    }
}

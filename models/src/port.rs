//! Named ports: vector-valued signals with a unit, laid out in flat buffers.
//!
//! Every component speaks in ports. A plant's inputs (`tau`) and outputs
//! (`q`, `qd`, `theta`, …), a controller's command and its internal signals
//! are each a [`Layout`]: an ordered list of [`Port`]s packed one after the
//! other into one `[f64]` buffer, so that the master loop moves plain slices
//! and the recorder can name every element (`/tick.plant.q[0]`).

use std::ops::Range;

/// A named vector-valued signal of a component, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Port {
    /// Name, unique within its layout (`q`, `theta`, `tau`, …).
    pub name: &'static str,
    /// SI unit of every element (`rad`, `rad/s`, `N·m`, …).
    pub unit: &'static str,
    /// Number of elements (the number of joints, usually).
    pub len: usize,
    /// One line saying what the signal is.
    pub description: &'static str,
}

impl Port {
    /// A port of `len` elements.
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        len: usize,
        description: &'static str,
    ) -> Self {
        Port {
            name,
            unit,
            len,
            description,
        }
    }
}

/// Ports packed one after the other into one flat buffer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    ports: Vec<Port>,
    offsets: Vec<usize>,
    len: usize,
}

impl Layout {
    /// The layout of `ports`, in the order given.
    ///
    /// # Panics
    /// If two ports share a name: that is a programming error of the
    /// component that declares them.
    pub fn new(ports: Vec<Port>) -> Self {
        let mut offsets = Vec::with_capacity(ports.len());
        let mut len = 0;
        for (i, port) in ports.iter().enumerate() {
            assert!(
                ports[..i].iter().all(|p| p.name != port.name),
                "port `{}` declared twice",
                port.name
            );
            offsets.push(len);
            len += port.len;
        }
        Layout {
            ports,
            offsets,
            len,
        }
    }

    /// The ports, in buffer order.
    pub fn ports(&self) -> &[Port] {
        &self.ports
    }

    /// Total number of elements of a buffer in this layout.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the layout holds no element.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The port called `name`, if any.
    pub fn port(&self, name: &str) -> Option<&Port> {
        self.ports.iter().find(|p| p.name == name)
    }

    /// The range of buffer elements of the port called `name`.
    pub fn range(&self, name: &str) -> Option<Range<usize>> {
        let i = self.ports.iter().position(|p| p.name == name)?;
        Some(self.offsets[i]..self.offsets[i] + self.ports[i].len)
    }

    /// Each port with its range in the buffer.
    pub fn ranges(&self) -> impl Iterator<Item = (&Port, Range<usize>)> {
        self.ports
            .iter()
            .zip(&self.offsets)
            .map(|(p, &o)| (p, o..o + p.len))
    }

    /// A zeroed buffer in this layout.
    pub fn zeros(&self) -> Vec<f64> {
        vec![0.0; self.len]
    }
}

/// A buffer read through its layout: named access to a component's signals.
#[derive(Debug, Clone, Copy)]
pub struct Signals<'a> {
    layout: &'a Layout,
    values: &'a [f64],
}

impl<'a> Signals<'a> {
    /// `values` read through `layout`.
    ///
    /// # Panics
    /// If the buffer's length is not the layout's.
    pub fn new(layout: &'a Layout, values: &'a [f64]) -> Self {
        assert_eq!(layout.len(), values.len(), "buffer does not fit its layout");
        Signals { layout, values }
    }

    /// The elements of port `name`.
    ///
    /// # Panics
    /// If there is no such port: components check the ports they need when
    /// they are put together (see [`crate::control::LawPorts::measured`]).
    pub fn get(&self, name: &str) -> &'a [f64] {
        match self.layout.range(name) {
            Some(range) => &self.values[range],
            None => panic!("no port `{name}` in this layout"),
        }
    }

    /// The layout read through.
    pub fn layout(&self) -> &'a Layout {
        self.layout
    }

    /// The whole flat buffer.
    pub fn values(&self) -> &'a [f64] {
        self.values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_are_packed_in_order() {
        let layout = Layout::new(vec![
            Port::new("q", "rad", 2, "link angle"),
            Port::new("qd", "rad/s", 2, "link rate"),
        ]);
        assert_eq!(layout.len(), 4);
        assert_eq!(layout.range("qd"), Some(2..4));
        let values = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(Signals::new(&layout, &values).get("qd"), &[3.0, 4.0]);
    }

    #[test]
    #[should_panic(expected = "declared twice")]
    fn duplicate_port_names_are_refused() {
        Layout::new(vec![
            Port::new("q", "rad", 1, ""),
            Port::new("q", "rad", 1, ""),
        ]);
    }
}

//! No control at all: the plant runs open loop, driven by nothing but its
//! own dynamics (an FMU without inputs, a free response from its start
//! values).

use super::{ControlError, ControlInput, ControlLaw, LawPorts};
use crate::port::Layout;

/// The law that measures nothing, commands nothing and records nothing.
#[derive(Debug, Clone)]
pub struct OpenLoop(LawPorts);

impl OpenLoop {
    /// The open loop: no measured, command or internal ports.
    pub fn new() -> Self {
        OpenLoop(LawPorts {
            measured: &[],
            command: Layout::new(Vec::new()),
            internal: Layout::new(Vec::new()),
        })
    }
}

impl Default for OpenLoop {
    fn default() -> Self {
        OpenLoop::new()
    }
}

impl ControlLaw for OpenLoop {
    type State = ();

    fn initial_state(&self) {}

    fn ports(&self) -> &LawPorts {
        &self.0
    }

    fn update(
        &self,
        _state: &mut (),
        _input: &ControlInput,
        _command: &mut [f64],
        _internal: &mut [f64],
    ) -> Result<(), ControlError> {
        Ok(())
    }
}

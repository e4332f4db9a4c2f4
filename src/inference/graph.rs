//! One opened, contract-checked graph and its run call.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use ort::session::{Session, SessionInputValue};
use ort::value::TensorRef;

use super::contract::{Dim, GraphContract};
use super::InferenceError;

/// An f32 input by name, in row-major order.
#[derive(Clone, Copy, Debug)]
pub struct GraphInput<'a> {
    pub name: &'static str,
    pub shape: &'a [usize],
    pub data: &'a [f32],
}

/// The contract's outputs of one run, copied out of ONNX Runtime's buffers.
#[derive(Clone, Debug, Default)]
pub struct GraphOutputs {
    outputs: Vec<(&'static str, Vec<i64>, Vec<f32>)>,
}

impl GraphOutputs {
    /// The values of output `name` (one of the contract's outputs).
    pub fn values(&self, name: &str) -> Option<&[f32]> {
        self.outputs.iter().find(|(n, _, _)| *n == name).map(|(_, _, v)| v.as_slice())
    }

    pub fn shape(&self, name: &str) -> Option<&[i64]> {
        self.outputs.iter().find(|(n, _, _)| *n == name).map(|(_, s, _)| s.as_slice())
    }
}

/// A session whose inputs and outputs were checked against a [`GraphContract`] when it was opened.
pub struct Graph {
    session: Session,
    path: PathBuf,
    contract: &'static GraphContract,
}

impl std::fmt::Debug for Graph {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Graph").field("path", &self.path).field("role", &self.contract.role).finish()
    }
}

impl Graph {
    pub(super) fn new(session: Session, path: PathBuf, contract: &'static GraphContract) -> Graph {
        Graph { session, path, contract }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn bad_input(&self, name: &str, reason: String) -> InferenceError {
        InferenceError::BadInput { path: self.path.clone(), name: name.to_string(), reason }
    }

    fn check_input(&self, input: &GraphInput<'_>) -> Result<(), InferenceError> {
        let Some(expected) = self.contract.inputs.iter().find(|c| c.name == input.name) else {
            return Err(self.bad_input(input.name, "not an input of this graph".into()));
        };
        let fits = expected.dims.len() == input.shape.len()
            && expected.dims.iter().zip(input.shape).all(|(d, &n)| match d {
                Dim::Fixed(f) => *f == n as i64,
                Dim::Any => n >= 1,
            });
        if !fits {
            return Err(self.bad_input(input.name, format!("shape {:?} does not fit {:?}", input.shape, expected.dims)));
        }
        let count: usize = input.shape.iter().product();
        if count != input.data.len() {
            return Err(self.bad_input(
                input.name,
                format!("{} values for shape {:?} ({count} expected)", input.data.len(), input.shape),
            ));
        }
        Ok(())
    }

    /// Runs the graph on `inputs` (every contract input exactly once) and returns the contract's outputs.
    pub fn run(&mut self, inputs: &[GraphInput<'_>]) -> Result<GraphOutputs, InferenceError> {
        for expected in self.contract.inputs {
            if !inputs.iter().any(|i| i.name == expected.name) {
                return Err(self.bad_input(expected.name, "not supplied".into()));
            }
        }
        let mut values: Vec<(Cow<'static, str>, SessionInputValue<'_>)> = Vec::with_capacity(inputs.len());
        for input in inputs {
            self.check_input(input)?;
            let tensor = TensorRef::from_array_view((input.shape, input.data))
                .map_err(|e| self.bad_input(input.name, e.to_string()))?;
            values.push((Cow::Borrowed(input.name), tensor.into()));
        }
        let path = self.path.clone();
        let contract = self.contract;
        let outputs = self
            .session
            .run(values)
            .map_err(|e| InferenceError::Run { path: path.clone(), reason: e.to_string() })?;
        let mut copied = Vec::with_capacity(contract.outputs.len());
        for expected in contract.outputs {
            let bad = |reason: String| InferenceError::BadOutput { path: path.clone(), name: expected.name.into(), reason };
            let value = outputs.get(expected.name).ok_or_else(|| bad("missing from the run's outputs".into()))?;
            let (shape, data) = value.try_extract_tensor::<f32>().map_err(|e| bad(e.to_string()))?;
            copied.push((expected.name, shape.iter().copied().collect(), data.to_vec()));
        }
        Ok(GraphOutputs { outputs: copied })
    }
}

//! What the code expects of a graph, and the check of a loaded graph against it.

use std::fmt;

/// One dimension of an expected tensor shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// Exactly this size.
    Fixed(i64),
    /// The graph may declare it symbolic (tf2onnx writes `unk__NNN` for batch axes) or any fixed size; the
    /// code supplies the actual size when it runs the graph.
    Any,
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Dim::Fixed(n) => write!(f, "{n}"),
            Dim::Any => f.write_str("?"),
        }
    }
}

/// An expected input or output: its name, shape and element type (always f32 for the graphs vfad runs).
#[derive(Clone, Copy, Debug)]
pub struct TensorContract {
    pub name: &'static str,
    pub dims: &'static [Dim],
}

/// What a piece of code expects of one graph file.
#[derive(Clone, Copy, Debug)]
pub struct GraphContract {
    /// Human name used in messages ("face detector").
    pub role: &'static str,
    pub inputs: &'static [TensorContract],
    pub outputs: &'static [TensorContract],
}

/// A tensor as a loaded graph declares it. `dims` uses -1 for a symbolic dimension, as ONNX Runtime reports
/// it; `element` is ONNX Runtime's element-type name, or a description for non-tensor values.
#[derive(Clone, Debug, PartialEq)]
pub struct TensorSignature {
    pub name: String,
    pub dims: Vec<i64>,
    pub element: String,
}

/// Inputs and outputs of a loaded graph, independent of `ort` types so the check is testable without a runtime.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GraphSignature {
    pub inputs: Vec<TensorSignature>,
    pub outputs: Vec<TensorSignature>,
}

const F32: &str = "f32";

fn shape_text(dims: &[i64]) -> String {
    let parts: Vec<String> = dims.iter().map(|&d| if d < 0 { "?".to_string() } else { d.to_string() }).collect();
    format!("[{}]", parts.join(", "))
}

fn contract_shape_text(dims: &[Dim]) -> String {
    let parts: Vec<String> = dims.iter().map(ToString::to_string).collect();
    format!("[{}]", parts.join(", "))
}

fn check_tensor(kind: &str, expected: &TensorContract, actual: &TensorSignature, mismatches: &mut Vec<String>) {
    let mut wrong = Vec::new();
    if actual.element != F32 {
        wrong.push(format!("element type {} (expected f32)", actual.element));
    }
    let shape_ok = actual.dims.len() == expected.dims.len()
        && expected.dims.iter().zip(&actual.dims).all(|(want, &got)| match want {
            Dim::Fixed(n) => got == *n,
            // -1 is how ONNX Runtime reports a symbolic dimension; 0 would be an empty tensor.
            Dim::Any => got != 0,
        });
    if !shape_ok {
        wrong.push(format!(
            "shape {} (expected {})",
            shape_text(&actual.dims),
            contract_shape_text(expected.dims)
        ));
    }
    if !wrong.is_empty() {
        mismatches.push(format!("{kind} '{}': {}", expected.name, wrong.join(", ")));
    }
}

fn names(tensors: &[TensorSignature]) -> String {
    let list: Vec<String> = tensors
        .iter()
        .map(|t| format!("'{}' {} {}", t.name, t.element, shape_text(&t.dims)))
        .collect();
    if list.is_empty() {
        "none".to_string()
    } else {
        list.join(", ")
    }
}

impl GraphContract {
    /// Every way `signature` differs from this contract, one readable line each; empty when it matches.
    ///
    /// Inputs must match exactly (the code feeds every input it knows and nothing else); outputs the code reads
    /// must exist and match, extra outputs are ignored.
    pub fn mismatches(&self, signature: &GraphSignature) -> Vec<String> {
        let mut mismatches = Vec::new();
        for expected in self.inputs {
            match signature.inputs.iter().find(|t| t.name == expected.name) {
                Some(actual) => check_tensor("input", expected, actual, &mut mismatches),
                None => mismatches.push(format!(
                    "input '{}' {} is missing (the graph has: {})",
                    expected.name,
                    contract_shape_text(expected.dims),
                    names(&signature.inputs)
                )),
            }
        }
        for actual in &signature.inputs {
            if !self.inputs.iter().any(|e| e.name == actual.name) {
                mismatches.push(format!(
                    "unexpected input '{}' {} {} (vfad feeds only: {})",
                    actual.name,
                    actual.element,
                    shape_text(&actual.dims),
                    self.inputs.iter().map(|e| format!("'{}'", e.name)).collect::<Vec<_>>().join(", ")
                ));
            }
        }
        for expected in self.outputs {
            match signature.outputs.iter().find(|t| t.name == expected.name) {
                Some(actual) => check_tensor("output", expected, actual, &mut mismatches),
                None => mismatches.push(format!(
                    "output '{}' {} is missing (the graph has: {})",
                    expected.name,
                    contract_shape_text(expected.dims),
                    names(&signature.outputs)
                )),
            }
        }
        mismatches
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONTRACT: GraphContract = GraphContract {
        role: "test graph",
        inputs: &[TensorContract { name: "input", dims: &[Dim::Any, Dim::Fixed(8), Dim::Fixed(3)] }],
        outputs: &[TensorContract { name: "scores", dims: &[Dim::Fixed(1), Dim::Fixed(4)] }],
    };

    fn tensor(name: &str, dims: &[i64], element: &str) -> TensorSignature {
        TensorSignature { name: name.into(), dims: dims.to_vec(), element: element.into() }
    }

    #[test]
    fn matching_graph_has_no_mismatch_and_symbolic_batch_is_accepted() {
        let signature = GraphSignature {
            inputs: vec![tensor("input", &[-1, 8, 3], "f32")],
            outputs: vec![tensor("scores", &[1, 4], "f32"), tensor("extra", &[2], "f32")],
        };
        assert!(CONTRACT.mismatches(&signature).is_empty());
        let fixed_batch = GraphSignature { inputs: vec![tensor("input", &[2, 8, 3], "f32")], ..signature };
        assert!(CONTRACT.mismatches(&fixed_batch).is_empty());
    }

    #[test]
    fn every_difference_is_reported_by_name() {
        let signature = GraphSignature {
            inputs: vec![tensor("input", &[1, 8, 4], "f16"), tensor("mask", &[1], "f32")],
            outputs: vec![tensor("logits", &[1, 4], "f32")],
        };
        let found = CONTRACT.mismatches(&signature);
        assert_eq!(found.len(), 3, "{found:#?}");
        assert!(found[0].contains("input 'input'") && found[0].contains("element type f16"));
        assert!(found[0].contains("shape [1, 8, 4] (expected [?, 8, 3])"));
        assert!(found[1].contains("unexpected input 'mask'"));
        assert!(found[2].contains("output 'scores' [1, 4] is missing") && found[2].contains("'logits'"));
    }

    #[test]
    fn rank_difference_is_a_mismatch() {
        let signature = GraphSignature {
            inputs: vec![tensor("input", &[8, 3], "f32")],
            outputs: vec![tensor("scores", &[1, 1, 4], "f32")],
        };
        assert_eq!(CONTRACT.mismatches(&signature).len(), 2);
    }
}

//! Named tensors, as a PyTorch `state_dict` hands them over.

use std::collections::HashMap;

use super::NetworkError;

/// One parameter: its shape and its values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    /// The shape, outermost first.
    pub shape: Vec<usize>,
    /// The values, row-major; `shape.iter().product()` of them.
    pub data: Vec<f32>,
}

/// A network's parameters by their PyTorch names (`"fusion.0.weight"`, ...).
#[derive(Debug, Clone, Default)]
pub struct Parameters {
    tensors: HashMap<String, Tensor>,
}

impl Parameters {
    /// No parameters yet.
    pub fn new() -> Self {
        Parameters::default()
    }

    /// Adds `name`; an error if the values do not fill the shape or are not finite.
    pub fn insert(
        &mut self,
        name: impl Into<String>,
        shape: Vec<usize>,
        data: Vec<f32>,
    ) -> Result<(), NetworkError> {
        let name = name.into();
        if shape.iter().product::<usize>() != data.len() {
            return Err(NetworkError::Invalid(format!(
                "parameter {name:?} has {} values for shape {shape:?}",
                data.len()
            )));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(NetworkError::Invalid(format!(
                "parameter {name:?} has a non-finite value at flat index {i}"
            )));
        }
        self.tensors.insert(name, Tensor { shape, data });
        Ok(())
    }

    /// Whether `name` is present.
    pub fn contains(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }

    /// The values of `name`, which must have shape `shape`.
    pub fn get(&self, name: &str, shape: &[usize]) -> Result<&[f32], NetworkError> {
        let tensor = self
            .tensors
            .get(name)
            .ok_or_else(|| NetworkError::Missing(name.to_owned()))?;
        if tensor.shape != shape {
            return Err(NetworkError::Shape {
                name: name.to_owned(),
                expected: shape.to_vec(),
                got: tensor.shape.clone(),
            });
        }
        Ok(&tensor.data)
    }

    /// The shape of `name`.
    pub fn shape(&self, name: &str) -> Result<&[usize], NetworkError> {
        self.tensors
            .get(name)
            .map(|t| t.shape.as_slice())
            .ok_or_else(|| NetworkError::Missing(name.to_owned()))
    }

    /// Every name, sorted (for error messages and checks that nothing is left over).
    pub fn names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self.tensors.keys().map(String::as_str).collect();
        names.sort_unstable();
        names
    }
}

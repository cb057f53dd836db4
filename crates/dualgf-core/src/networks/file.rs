//! Field files (format 2): safetensors weights with a JSON description.
//!
//! The format is written by `python/dualgf/fields/field_file.py`: a safetensors file whose
//! `__metadata__["dualgf"]` is a JSON object with the field's noise level, state layout and
//! the network's registry name and constructor options, and whose tensors are the network's
//! PyTorch `state_dict` (float32). Reading one parses JSON and copies floats; nothing in the
//! file is executed.

use std::path::Path;

use safetensors::{Dtype, SafeTensors};
use serde::Deserialize;
use serde_json::{Map, Value};

use super::{NetworkError, Parameters};

/// The `format` value of a field file.
pub const FIELD_FORMAT: &str = "dualgf-field";
/// The format version this reader reads.
pub const FIELD_FORMAT_VERSION: u32 = 2;
/// The key of the JSON description in the safetensors metadata.
pub const FIELD_METADATA_KEY: &str = "dualgf";

/// The network a field file holds: its registry name and constructor options.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct NetworkDescription {
    /// The registry name (`"navigation-posterior-mlp"`, `"ball-gnn"`, ...).
    pub name: String,
    /// The constructor's keyword arguments, resolved.
    pub options: Map<String, Value>,
}

/// A field file's description (the keys the core reads; others are kept by Python).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMetadata {
    /// Always [`FIELD_FORMAT`].
    pub format: String,
    /// Always [`FIELD_FORMAT_VERSION`].
    pub format_version: u32,
    /// The task or family the field was trained for.
    pub task: String,
    /// `"target"` or `"support"`.
    pub kind: String,
    /// The noise level the field is read at.
    pub t: f64,
    /// σ of the VE-SDE.
    pub sigma: f64,
    /// The state layout's signature (`"*agent:2,goal:2,obstacle0:5,..."`).
    pub layout: String,
    /// The agent part's width.
    pub agent_dim: usize,
    /// The state width.
    pub dim: usize,
    /// The network reads states with any number of objects of the layout's kind.
    pub any_count: bool,
    /// The network.
    pub network: NetworkDescription,
}

impl FieldMetadata {
    /// Parses and checks the JSON description.
    pub fn from_json(json: &str) -> Result<Self, NetworkError> {
        let bad = |m: String| NetworkError::File(format!("the field metadata {m}"));
        let value: Value =
            serde_json::from_str(json).map_err(|e| bad(format!("is not JSON: {e}")))?;
        let object = value
            .as_object()
            .ok_or_else(|| bad("must be a JSON object".into()))?;
        // Each key on its own, so that an error names it.
        fn key<T: serde::de::DeserializeOwned>(
            object: &Map<String, Value>,
            name: &str,
            bad: &impl Fn(String) -> NetworkError,
        ) -> Result<T, NetworkError> {
            let value = object.get(name).cloned().unwrap_or(Value::Null);
            serde_json::from_value(value).map_err(|e| bad(format!("key {name:?}: {e}")))
        }
        let meta = FieldMetadata {
            format: key(object, "format", &bad)?,
            format_version: key(object, "format_version", &bad)?,
            task: key(object, "task", &bad)?,
            kind: key(object, "kind", &bad)?,
            t: key(object, "t", &bad)?,
            sigma: key(object, "sigma", &bad)?,
            layout: key(object, "layout", &bad)?,
            agent_dim: key(object, "agent_dim", &bad)?,
            dim: key(object, "dim", &bad)?,
            any_count: key::<Option<bool>>(object, "any_count", &bad)?.unwrap_or(false),
            network: key(object, "network", &bad)?,
        };
        meta.check()?;
        Ok(meta)
    }

    fn check(&self) -> Result<(), NetworkError> {
        let bad = |m: String| Err(NetworkError::File(m));
        if self.format != FIELD_FORMAT || self.format_version != FIELD_FORMAT_VERSION {
            return bad(format!(
                "format {:?} version {}, expected {FIELD_FORMAT:?} version {FIELD_FORMAT_VERSION}",
                self.format, self.format_version
            ));
        }
        if !(self.t.is_finite() && self.t > 0.0 && self.t <= 1.0) {
            return bad(format!("t must be in (0, 1], got {}", self.t));
        }
        if !(self.sigma.is_finite() && self.sigma > 1.0) {
            return bad(format!("sigma must be finite and > 1, got {}", self.sigma));
        }
        if self.agent_dim == 0 || self.agent_dim > self.dim {
            return bad(format!(
                "need 1 <= agent_dim <= dim, got {} and {}",
                self.agent_dim, self.dim
            ));
        }
        if self.kind != "target" && self.kind != "support" {
            return bad(format!(
                "kind must be target or support, got {:?}",
                self.kind
            ));
        }
        let segments = self.segments()?;
        let (dim, agent_dim) = segments.iter().fold((0, 0), |(d, a), s| {
            (d + s.width, a + if s.agent { s.width } else { 0 })
        });
        if (dim, agent_dim) != (self.dim, self.agent_dim) {
            return bad(format!(
                "the layout has d = {dim}, d_a = {agent_dim}; the file says {}, {}",
                self.dim, self.agent_dim
            ));
        }
        Ok(())
    }

    /// The layout's segments, in order.
    pub fn segments(&self) -> Result<Vec<LayoutSegment>, NetworkError> {
        self.layout
            .split(',')
            .map(|part| {
                let (agent, part) = match part.strip_prefix('*') {
                    Some(rest) => (true, rest),
                    None => (false, part),
                };
                let parsed = part.split_once(':').and_then(|(name, width)| {
                    let width = width.parse::<usize>().ok().filter(|&w| w > 0)?;
                    (!name.is_empty()).then(|| LayoutSegment {
                        name: name.to_string(),
                        width,
                        agent,
                    })
                });
                parsed.ok_or_else(|| {
                    NetworkError::File(format!(
                        "layout {:?} has a malformed segment {part:?}",
                        self.layout
                    ))
                })
            })
            .collect()
    }

    /// The option `key` of the network, or an error naming it.
    pub fn option(&self, key: &str) -> Result<&Value, NetworkError> {
        self.network.options.get(key).ok_or_else(|| {
            NetworkError::File(format!(
                "network {:?} has no option {key:?}",
                self.network.name
            ))
        })
    }

    /// The option `key` as a float.
    pub fn option_f64(&self, key: &str) -> Result<f64, NetworkError> {
        self.option(key)?
            .as_f64()
            .ok_or_else(|| self.wrong_type(key, "a number"))
    }

    /// The option `key` as a bool.
    pub fn option_bool(&self, key: &str) -> Result<bool, NetworkError> {
        self.option(key)?
            .as_bool()
            .ok_or_else(|| self.wrong_type(key, "a bool"))
    }

    /// The option `key` as a string.
    pub fn option_str(&self, key: &str) -> Result<&str, NetworkError> {
        self.option(key)?
            .as_str()
            .ok_or_else(|| self.wrong_type(key, "a string"))
    }

    /// The option `key` as `None` (JSON null) or `N` numbers.
    pub fn option_floats<const N: usize>(
        &self,
        key: &str,
    ) -> Result<Option<[f64; N]>, NetworkError> {
        let value = self.option(key)?;
        if value.is_null() {
            return Ok(None);
        }
        let values: Option<Vec<f64>> = value
            .as_array()
            .map(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<_>>>())
            .and_then(|v| v);
        values
            .and_then(|v| <[f64; N]>::try_from(v).ok())
            .map(Some)
            .ok_or_else(|| self.wrong_type(key, &format!("null or {N} numbers")))
    }

    /// The option `key` as `None` (JSON null) or a number.
    pub fn option_optional_f64(&self, key: &str) -> Result<Option<f64>, NetworkError> {
        let value = self.option(key)?;
        if value.is_null() {
            return Ok(None);
        }
        value
            .as_f64()
            .map(Some)
            .ok_or_else(|| self.wrong_type(key, "null or a number"))
    }

    fn wrong_type(&self, key: &str, expected: &str) -> NetworkError {
        NetworkError::File(format!(
            "option {key:?} of network {:?} must be {expected}",
            self.network.name
        ))
    }
}

/// One `name:width` segment of a layout signature (`*` marks the agent's).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayoutSegment {
    /// The segment's name (`"agent"`, `"goal"`, `"obstacle0"`, `"ball3"`, ...).
    pub name: String,
    /// Its width.
    pub width: usize,
    /// Whether it belongs to the agent part.
    pub agent: bool,
}

/// A field file read into memory: its description and its weights.
#[derive(Debug, Clone)]
pub struct FieldFile {
    /// The description.
    pub metadata: FieldMetadata,
    /// The weights, by their PyTorch names.
    pub parameters: Parameters,
}

impl FieldFile {
    /// Reads the field file at `path`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, NetworkError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path)
            .map_err(|e| NetworkError::File(format!("{}: {e}", path.display())))?;
        Self::parse(&bytes).map_err(|e| match e {
            NetworkError::File(m) => NetworkError::File(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parses the bytes of a field file.
    pub fn parse(bytes: &[u8]) -> Result<Self, NetworkError> {
        let not_a_field = |m: String| NetworkError::File(format!("not a dualgf field file ({m})"));
        let (_, header) =
            SafeTensors::read_metadata(bytes).map_err(|e| not_a_field(e.to_string()))?;
        let json = header
            .metadata()
            .as_ref()
            .and_then(|m| m.get(FIELD_METADATA_KEY))
            .ok_or_else(|| not_a_field(format!("no {FIELD_METADATA_KEY:?} metadata")))?;
        let metadata = FieldMetadata::from_json(json)?;
        let tensors = SafeTensors::deserialize(bytes).map_err(|e| not_a_field(e.to_string()))?;
        let mut parameters = Parameters::new();
        for (name, view) in tensors.iter() {
            if view.dtype() != Dtype::F32 {
                return Err(NetworkError::File(format!(
                    "tensor {name:?} has dtype {:?}, expected F32",
                    view.dtype()
                )));
            }
            let data = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            parameters.insert(name, view.shape().to_vec(), data)?;
        }
        Ok(FieldFile {
            metadata,
            parameters,
        })
    }
}

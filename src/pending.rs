//! Temporary stand-ins until the stage modules land.
#![allow(missing_docs)]
use serde::{Deserialize, Serialize};
macro_rules! params { ($($n:ident),*) => { $(
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
    #[serde(default, deny_unknown_fields)]
    pub struct $n { pub a: f64 }
)* } }
params!(DomeParams, TorusParams, HyparParams, RevolutionParams, WaveParams);
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct FabricationSettings { pub joint_gap: f64 }
impl FabricationSettings { pub fn validate(&self) -> Result<(), String> { Ok(()) } }

//! Error types. Hand-written `Display` keeps this crate free of dependencies.

use core::fmt;

/// An event outside the region where a spacetime's coordinates are valid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DomainError {
    /// A coordinate is NaN or infinite.
    NotFinite {
        /// Which coordinate ("t", "x", "y" or "z").
        coordinate: &'static str,
        /// Its value.
        value: f64,
    },
    /// The event is on or inside a coordinate singularity at the horizon (Boyer-Lindquist and
    /// isotropic coordinates do not cover the horizon).
    InsideHorizon {
        /// The metric's name.
        metric: &'static str,
        /// The event's radial coordinate.
        radius: f64,
        /// The horizon's radial coordinate.
        horizon: f64,
    },
    /// The event is at (or numerically too close to) a curvature singularity.
    Singular {
        /// The metric's name.
        metric: &'static str,
        /// The event's radial coordinate.
        radius: f64,
    },
    /// The time coordinate is outside the spacetime's range (FLRW needs t > 0).
    TimeOutOfRange {
        /// The metric's name.
        metric: &'static str,
        /// The time coordinate.
        t: f64,
    },
}

impl fmt::Display for DomainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            DomainError::NotFinite { coordinate, value } => {
                write!(f, "coordinate {coordinate} = {value} is not finite")
            }
            DomainError::InsideHorizon {
                metric,
                radius,
                horizon,
            } => write!(
                f,
                "{metric}: radius r = {radius} is on or inside the horizon r_H = {horizon}, \
                 where these coordinates are singular"
            ),
            DomainError::Singular { metric, radius } => {
                write!(
                    f,
                    "{metric}: radius r = {radius} is at the curvature singularity"
                )
            }
            DomainError::TimeOutOfRange { metric, t } => {
                write!(
                    f,
                    "{metric}: time t = {t} is outside the spacetime (need t > 0)"
                )
            }
        }
    }
}

impl std::error::Error for DomainError {}

/// An invalid physical parameter of a spacetime.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// The metric's name.
    pub metric: &'static str,
    /// The parameter's name.
    pub parameter: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy.
    pub requirement: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: parameter {} = {} is invalid: {}",
            self.metric, self.parameter, self.value, self.requirement
        )
    }
}

impl std::error::Error for ParamError {}

/// Checks that `value` is finite and positive.
pub(crate) fn positive(
    metric: &'static str,
    parameter: &'static str,
    value: f64,
) -> Result<f64, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError {
            metric,
            parameter,
            value,
            requirement: "must be finite and > 0",
        })
    }
}

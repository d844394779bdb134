//! A bottle held in the robot's hand: empty mass plus liquid, which flows
//! out once the tilt passes the pouring angle of the current fill level.

use nalgebra::{Matrix3, Vector3};

use crate::error::{finite, positive, SimError};
use crate::wam::RigidBody;

/// The bottle's geometry, masses, flow law and grip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BottleSpec {
    /// Mass of the empty bottle (kg).
    pub empty_mass: f64,
    /// Liquid mass when full (kg).
    pub capacity: f64,
    /// Inner height (m).
    pub height: f64,
    /// Inner radius (m).
    pub radius: f64,
    /// Flow per radian of tilt beyond the pouring angle (kg/s/rad).
    pub flow_gain: f64,
    /// Largest flow, set by the neck (kg/s).
    pub max_flow: f64,
    /// The bottle's axis (bottom to mouth), unit vector in frame 7.
    pub axis: Vector3<f64>,
    /// The bottle's centre in frame 7 (m).
    pub center: Vector3<f64>,
}

impl BottleSpec {
    /// A 0.75 l water bottle (0.35 kg empty, 0.25 m x 0.04 m inner radius),
    /// held upright across the palm, 0.11 m out of the tool plate, its
    /// axis along frame 7's `-y` (upright when `-y_7` points up).
    pub fn water() -> Self {
        BottleSpec {
            empty_mass: 0.35,
            capacity: 0.75,
            height: 0.25,
            radius: 0.04,
            flow_gain: 0.8,
            max_flow: 0.3,
            axis: -Vector3::y(),
            center: Vector3::new(0.0, 0.0, 0.11),
        }
    }

    fn validate(&self) -> Result<(), SimError> {
        finite("bottle empty_mass", self.empty_mass)?;
        positive("bottle capacity", self.capacity)?;
        positive("bottle height", self.height)?;
        positive("bottle radius", self.radius)?;
        positive("bottle flow_gain", self.flow_gain)?;
        positive("bottle max_flow", self.max_flow)?;
        crate::error::non_negative("bottle empty_mass", self.empty_mass)?;
        crate::error::all_finite("bottle center", self.center.iter())?;
        let n = self.axis.norm();
        if !n.is_finite() || (n - 1.0).abs() > 1e-9 {
            return Err(SimError::OutOfRange {
                what: "bottle axis (norm)".into(),
                value: n,
                range: "a unit vector",
            });
        }
        Ok(())
    }
}

/// A bottle and the liquid in it, with the amount poured so far.
#[derive(Debug, Clone, PartialEq)]
pub struct Bottle {
    spec: BottleSpec,
    liquid: f64,
    poured: f64,
}

impl Bottle {
    /// A bottle filled to `fill` (fraction of the capacity, in [0, 1]).
    ///
    /// # Errors
    /// An invalid spec or `fill` outside [0, 1].
    pub fn new(spec: BottleSpec, fill: f64) -> Result<Self, SimError> {
        spec.validate()?;
        finite("fill", fill)?;
        if !(0.0..=1.0).contains(&fill) {
            return Err(SimError::OutOfRange {
                what: "fill".into(),
                value: fill,
                range: "[0, 1]",
            });
        }
        Ok(Bottle {
            spec,
            liquid: fill * spec.capacity,
            poured: 0.0,
        })
    }

    /// The spec.
    pub fn spec(&self) -> &BottleSpec {
        &self.spec
    }

    /// Liquid left (kg).
    pub fn remaining(&self) -> f64 {
        self.liquid
    }

    /// Liquid poured so far (kg).
    pub fn poured(&self) -> f64 {
        self.poured
    }

    /// Fill level, fraction of the capacity.
    pub fn fill(&self) -> f64 {
        self.liquid / self.spec.capacity
    }

    /// The tilt (rad) at which the liquid surface reaches the mouth.
    ///
    /// Cross-section model (width `2r`, height `h`, fill `f`): for `f >= 1/2`
    /// the surface meets the far wall, `tan a = h (1 - f) / r`; below, it
    /// meets the bottom, `tan a = h / (4 r f)`. The two agree at `f = 1/2`;
    /// an empty bottle gives pi/2.
    pub fn pouring_angle(&self) -> f64 {
        let f = self.fill().clamp(0.0, 1.0);
        let (h, r) = (self.spec.height, self.spec.radius);
        if f >= 0.5 {
            (h * (1.0 - f)).atan2(r)
        } else {
            h.atan2(4.0 * r * f)
        }
    }

    /// The tilt (rad from upright) for the rotation `rot7` of frame 7.
    pub fn tilt(&self, rot7: &Matrix3<f64>) -> f64 {
        (rot7 * self.spec.axis).z.clamp(-1.0, 1.0).acos()
    }

    /// Lets liquid flow for `dt` seconds at tilt `tilt`; returns the flow
    /// (kg/s): `min(max_flow, flow_gain (tilt - pouring angle))` beyond the
    /// pouring angle, 0 before it.
    pub fn pour(&mut self, tilt: f64, dt: f64) -> f64 {
        let excess = tilt - self.pouring_angle();
        if !(excess > 0.0 && dt > 0.0) || self.liquid <= 0.0 {
            return 0.0;
        }
        let rate = (self.spec.flow_gain * excess).min(self.spec.max_flow);
        let out = (rate * dt).min(self.liquid);
        self.liquid -= out;
        self.poured += out;
        out / dt
    }

    /// The bottle and its liquid as one rigid body in frame 7 (the liquid is
    /// treated as rigid, filling the bottle from the bottom).
    pub fn body(&self) -> RigidBody {
        let s = &self.spec;
        let glass = RigidBody::cylinder(s.empty_mass, s.radius, s.height, s.axis, s.center);
        let level = s.height * self.fill().clamp(0.0, 1.0);
        let liquid_center = s.center + s.axis * (level / 2.0 - s.height / 2.0);
        let liquid = RigidBody::cylinder(self.liquid, s.radius, level, s.axis, liquid_center);
        glass.combine(&liquid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pouring_angle_grows_as_the_bottle_empties() {
        let spec = BottleSpec::water();
        let mut prev = -1.0;
        for k in (0..=10).rev() {
            let b = Bottle::new(spec, k as f64 / 10.0).unwrap();
            let a = b.pouring_angle();
            assert!(a > prev, "fill {k}: {a}");
            prev = a;
        }
        assert!(Bottle::new(spec, 1.0).unwrap().pouring_angle().abs() < 1e-12);
        let empty = Bottle::new(spec, 0.0).unwrap().pouring_angle();
        assert!((empty - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(Bottle::new(spec, 1.5).is_err());
        assert!(Bottle::new(spec, f64::NAN).is_err());
    }

    #[test]
    fn flow_starts_at_the_pouring_angle_and_conserves_mass() {
        let mut b = Bottle::new(BottleSpec::water(), 0.8).unwrap();
        let a = b.pouring_angle();
        assert_eq!(b.pour(a - 0.01, 0.002), 0.0);
        let slow = b.clone().pour(a + 0.05, 0.002);
        let fast = b.clone().pour(a + 0.2, 0.002);
        assert!(slow > 0.0 && fast > slow);
        let total = b.remaining();
        for _ in 0..5000 {
            b.pour(2.0, 0.002);
        }
        assert!((b.poured() + b.remaining() - total).abs() < 1e-12);
        assert!(b.remaining() < 0.01 * total, "{}", b.remaining());
        let m = b.body().mass;
        assert!((m - 0.35 - b.remaining()).abs() < 1e-12);
    }
}

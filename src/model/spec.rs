//! The element descriptions a [`super::ModelBuilder`] takes: bodies, support springs and
//! contacts as a user states them (named corners, directions, disc faces), before they are
//! resolved into the model's geometry.

use crate::laws::Switch;

/// A named point of a body's rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
    Centre,
}

/// Where on a body an element is attached: a corner, or a point in the body frame (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum At {
    Corner(Corner),
    Point([f64; 2]),
}

impl From<Corner> for At {
    fn from(c: Corner) -> At {
        At::Corner(c)
    }
}

impl From<[f64; 2]> for At {
    fn from(p: [f64; 2]) -> At {
        At::Point(p)
    }
}

/// Which face of the disc a contact presses on: the top face is at y = 0, the bottom face
/// at y = -thickness.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscFace {
    Top,
    Bottom,
}

/// A rigid rectangle of width 2w and height 2h.
#[derive(Clone, Debug, PartialEq)]
pub struct BodySpec {
    pub name: String,
    pub mass: f64,
    /// `None`: a uniform plate, m((2w)^2 + (2h)^2)/12.
    pub inertia: Option<f64>,
    pub width: f64,
    pub height: f64,
    pub x: f64,
    /// `None`: from the body's first contact, compressed by its pretension.
    pub y: Option<f64>,
    pub theta_deg: f64,
    pub locked_rotation: bool,
}

impl BodySpec {
    /// A body of `mass` (kg) and size `width` x `height` (m), centred at x = 0, unrotated.
    pub fn new(name: &str, mass: f64, width: f64, height: f64) -> Self {
        BodySpec {
            name: name.into(),
            mass,
            inertia: None,
            width,
            height,
            x: 0.0,
            y: None,
            theta_deg: 0.0,
            locked_rotation: false,
        }
    }
    pub fn inertia(mut self, inertia: f64) -> Self {
        self.inertia = Some(inertia);
        self
    }
    /// Reference centre x, m.
    pub fn x(mut self, x: f64) -> Self {
        self.x = x;
        self
    }
    /// Reference centre y, m (required for a body without contacts).
    pub fn y(mut self, y: f64) -> Self {
        self.y = Some(y);
        self
    }
    pub fn theta_deg(mut self, theta: f64) -> Self {
        self.theta_deg = theta;
        self
    }
    /// Hold the rotation (a particle).
    pub fn locked_rotation(mut self) -> Self {
        self.locked_rotation = true;
        self
    }
}

/// Where the far end of a support spring is, and how it is given.
#[derive(Clone, Debug, PartialEq)]
pub enum AnchorSpec {
    /// In direction `deg` (from +x counter-clockwise) at the free length: unstretched at rest.
    /// `on`: the body holding the anchor, `None` for the ground.
    Angle { on: Option<String>, deg: f64 },
    /// The anchor point itself, in the frame of `on` (world for the ground).
    Point { on: Option<String>, point: [f64; 2] },
}

/// A support spring from a body point to the ground or to another body.
#[derive(Clone, Debug, PartialEq)]
pub struct SpringSpec {
    pub name: String,
    pub body: String,
    pub at: At,
    pub k: f64,
    pub free_length: f64,
    pub anchor: AnchorSpec,
    /// Parallel dashpot, N s/m (default 0).
    pub c: f64,
}

impl SpringSpec {
    /// A spring of stiffness `k` (N/m) and `free_length` (m) on `body` at `at`, anchored to
    /// the ground straight up until one of the `to_*` methods says otherwise.
    pub fn new(name: &str, body: &str, at: impl Into<At>, k: f64, free_length: f64) -> Self {
        SpringSpec {
            name: name.into(),
            body: body.into(),
            at: at.into(),
            k,
            free_length,
            anchor: AnchorSpec::Angle {
                on: None,
                deg: 90.0,
            },
            c: 0.0,
        }
    }
    /// A parallel dashpot of `c` N s/m (Kelvin-Voigt).
    pub fn damping(mut self, c: f64) -> Self {
        self.c = c;
        self
    }
    /// Anchored to the ground in direction `deg`, unstretched at rest.
    pub fn to_ground(mut self, deg: f64) -> Self {
        self.anchor = AnchorSpec::Angle { on: None, deg };
        self
    }
    /// Anchored to body `on` in direction `deg`, unstretched at rest.
    pub fn to_body(mut self, on: &str, deg: f64) -> Self {
        self.anchor = AnchorSpec::Angle {
            on: Some(on.into()),
            deg,
        };
        self
    }
    /// Anchored at a ground point (world frame).
    pub fn to_ground_point(mut self, point: [f64; 2]) -> Self {
        self.anchor = AnchorSpec::Point { on: None, point };
        self
    }
    /// Anchored at a point of body `on` (its frame).
    pub fn to_body_point(mut self, on: &str, point: [f64; 2]) -> Self {
        self.anchor = AnchorSpec::Point {
            on: Some(on.into()),
            point,
        };
        self
    }
}

/// A vertical contact spring from a body point to a disc face.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSpec {
    pub name: String,
    pub body: String,
    pub at: At,
    pub face: DiscFace,
    pub k: f64,
    pub free_length: f64,
    /// `None`: the model's pretension P0.
    pub pretension: Option<f64>,
    pub switch: Switch,
    /// Parallel dashpot, N s/m (default 0).
    pub c: f64,
}

/// Default regularising factor of the smooth switch, 1/m.
pub const DEFAULT_SIGMA: f64 = 1e6;

impl ContactSpec {
    /// A contact of stiffness `k` and `free_length`, smooth switch with sigma = 1e6 1/m.
    pub fn new(
        name: &str,
        body: &str,
        at: impl Into<At>,
        face: DiscFace,
        k: f64,
        free_length: f64,
    ) -> Self {
        ContactSpec {
            name: name.into(),
            body: body.into(),
            at: at.into(),
            face,
            k,
            free_length,
            pretension: None,
            switch: Switch::Smooth {
                sigma: DEFAULT_SIGMA,
            },
            c: 0.0,
        }
    }
    /// A parallel dashpot of `c` N s/m (Kelvin-Voigt).
    pub fn damping(mut self, c: f64) -> Self {
        self.c = c;
        self
    }
    pub fn pretension(mut self, p: f64) -> Self {
        self.pretension = Some(p);
        self
    }
    pub fn switch(mut self, s: Switch) -> Self {
        self.switch = s;
        self
    }
}

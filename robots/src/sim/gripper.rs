//! Any simulated device behind one type, chosen by [`Device`].
//!
//! [`SimGripper`] wraps the 2F-85 (current or calibrated-force readout), the RG6 and the FT300
//! press, implements [`Gripper`] by delegation and adds placing/taking the object.

use crate::device::gripper::{Gripper, GripperError, SqueezeCommand, SqueezeReport};
use crate::device::{Device, RawSample};

use super::gripper_2f85::{Gripper2F85, Readout};
use super::gripper_rg6::GripperRg6;
use super::object::SimObject;
use super::press_ft300::PressFt300;

/// One simulated squeezing device.
#[derive(Clone, Debug)]
pub enum SimGripper {
    /// `Device::Robotiq2F85` (current readout) or `Device::Force` (calibrated force readout).
    Robotiq2F85(Gripper2F85),
    OnRobotRg6(GripperRg6),
    RobotiqFt300(PressFt300),
}

impl SimGripper {
    /// The simulated device for `device`, open and empty; noise deterministic for `seed`.
    pub fn new(device: Device, seed: u64) -> SimGripper {
        match device {
            Device::Robotiq2F85 => {
                SimGripper::Robotiq2F85(Gripper2F85::new(Readout::Current, seed))
            }
            Device::Force => SimGripper::Robotiq2F85(Gripper2F85::new(Readout::Force, seed)),
            Device::OnRobotRg6 => SimGripper::OnRobotRg6(GripperRg6::new(seed)),
            Device::RobotiqFt300 => SimGripper::RobotiqFt300(PressFt300::new(seed)),
        }
    }

    /// The same device with noise-free measurements (quantisation stays).
    pub fn without_noise(self) -> SimGripper {
        match self {
            SimGripper::Robotiq2F85(g) => SimGripper::Robotiq2F85(g.without_noise()),
            SimGripper::OnRobotRg6(g) => SimGripper::OnRobotRg6(g.without_noise()),
            SimGripper::RobotiqFt300(g) => SimGripper::RobotiqFt300(g.without_noise()),
        }
    }

    /// The widest gap the device opens to (mm).
    pub fn max_width_mm(&self) -> f64 {
        match self {
            SimGripper::Robotiq2F85(_) => crate::device::robotiq_2f85::MAX_WIDTH_MM,
            SimGripper::OnRobotRg6(_) => crate::device::onrobot_rg6::MAX_WIDTH_MM,
            SimGripper::RobotiqFt300(_) => super::press_ft300::MAX_GAP_MM,
        }
    }

    /// Places an object in the jaws (or under the press); returns the previous one.
    pub fn place(&mut self, object: SimObject) -> Option<SimObject> {
        match self {
            SimGripper::Robotiq2F85(g) => g.place(object),
            SimGripper::OnRobotRg6(g) => g.place(object),
            SimGripper::RobotiqFt300(g) => g.place(object),
        }
    }

    /// Takes the object out.
    pub fn take(&mut self) -> Option<SimObject> {
        match self {
            SimGripper::Robotiq2F85(g) => g.take(),
            SimGripper::OnRobotRg6(g) => g.take(),
            SimGripper::RobotiqFt300(g) => g.take(),
        }
    }

    pub fn object(&self) -> Option<&SimObject> {
        match self {
            SimGripper::Robotiq2F85(g) => g.object(),
            SimGripper::OnRobotRg6(g) => g.object(),
            SimGripper::RobotiqFt300(g) => g.object(),
        }
    }

    fn inner(&self) -> &dyn Gripper {
        match self {
            SimGripper::Robotiq2F85(g) => g,
            SimGripper::OnRobotRg6(g) => g,
            SimGripper::RobotiqFt300(g) => g,
        }
    }

    fn inner_mut(&mut self) -> &mut dyn Gripper {
        match self {
            SimGripper::Robotiq2F85(g) => g,
            SimGripper::OnRobotRg6(g) => g,
            SimGripper::RobotiqFt300(g) => g,
        }
    }
}

impl Gripper for SimGripper {
    fn device(&self) -> Device {
        self.inner().device()
    }

    fn width_mm(&self) -> f64 {
        self.inner().width_mm()
    }

    fn move_to_width(&mut self, width_mm: f64) -> Result<(), GripperError> {
        self.inner_mut().move_to_width(width_mm)
    }

    fn open(&mut self) -> Result<(), GripperError> {
        self.inner_mut().open()
    }

    fn squeeze(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample),
    ) -> Result<SqueezeReport, GripperError> {
        self.inner_mut().squeeze(cmd, on_sample)
    }
}

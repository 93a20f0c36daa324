//! Finding the relay: serial ports and the micro:bit's USB id.

use std::path::{Path, PathBuf};

use crate::robot::BackendError;

/// USB vendor id of the micro:bit's interface chip (ARM mbed / DAPLink).
pub const MICROBIT_VID: u16 = 0x0D28;
/// USB product id of the micro:bit's DAPLink CMSIS-DAP interface.
pub const MICROBIT_PID: u16 = 0x0204;
/// The micro:bit's USB serial speed.
pub const DEFAULT_BAUD: u32 = 115_200;

/// One serial port, for `amrlab ports`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    pub path: String,
    /// USB VID:PID is 0D28:0204.
    pub is_microbit: bool,
    /// "USB 0d28:0204 ARM BBC micro:bit CMSIS-DAP", "PCI", ...
    pub description: String,
}

impl std::fmt::Display for PortInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mark = if self.is_microbit { "micro:bit" } else { "" };
        write!(f, "{:<20} {:<10} {}", self.path, mark, self.description)
    }
}

/// Every serial port of the machine, micro:bits first. USB ids come from sysfs (no libudev).
pub fn list_ports() -> Vec<PortInfo> {
    #[cfg(target_os = "linux")]
    if !Path::new("/sys/class/tty").is_dir() {
        return Vec::new(); // serialport panics without it (containers)
    }
    let ports = serialport::available_ports().unwrap_or_default();
    let mut rows: Vec<PortInfo> = ports.into_iter().map(port_info).collect();
    rows.sort_by(|a, b| b.is_microbit.cmp(&a.is_microbit).then(a.path.cmp(&b.path)));
    rows
}

fn port_info(p: serialport::SerialPortInfo) -> PortInfo {
    use serialport::SerialPortType::*;
    let (is_microbit, description) = match &p.port_type {
        UsbPort(u) => {
            let mut d = format!("USB {:04x}:{:04x}", u.vid, u.pid);
            for s in [&u.manufacturer, &u.product].into_iter().flatten() {
                d.push(' ');
                d.push_str(s);
            }
            if let Some(s) = &u.serial_number {
                d.push_str(&format!(" (serial {s})"));
            }
            (u.vid == MICROBIT_VID && u.pid == MICROBIT_PID, d)
        }
        PciPort => (false, "PCI".into()),
        BluetoothPort => (false, "Bluetooth".into()),
        Unknown => (false, "serial".into()),
    };
    PortInfo {
        path: p.port_name,
        is_microbit,
        description,
    }
}

/// The path of the first micro:bit found by USB id.
pub fn find_microbit() -> Result<PathBuf, BackendError> {
    list_ports()
        .into_iter()
        .find(|p| p.is_microbit)
        .map(|p| PathBuf::from(p.path))
        .ok_or_else(|| {
            BackendError::Other(format!(
                "no micro:bit found (USB {MICROBIT_VID:04x}:{MICROBIT_PID:04x}); plug it in or give --port PATH"
            ))
        })
}

/// Which port to open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PortChoice {
    Path(PathBuf),
    /// The first micro:bit by USB id, looked up again on every reconnect.
    Auto,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_microbits_by_usb_id() {
        let usb = |vid, pid| serialport::SerialPortInfo {
            port_name: "/dev/ttyACM0".into(),
            port_type: serialport::SerialPortType::UsbPort(serialport::UsbPortInfo {
                vid,
                pid,
                serial_number: Some("9904".into()),
                manufacturer: Some("ARM".into()),
                product: Some("BBC micro:bit CMSIS-DAP".into()),
            }),
        };
        let p = port_info(usb(0x0D28, 0x0204));
        assert!(p.is_microbit);
        assert_eq!(
            p.description,
            "USB 0d28:0204 ARM BBC micro:bit CMSIS-DAP (serial 9904)"
        );
        assert!(p.to_string().contains("micro:bit"));
        assert!(!port_info(usb(0x0403, 0x6001)).is_microbit);
    }
}

//! Prints the AttitudeController FMU's modelDescription.xml (run by the packer).
use netpocket_fmi::Model;

fn main() {
    print!(
        "{}",
        attitude_controller::fmi_binding::AttitudeController::description().to_xml()
    );
}

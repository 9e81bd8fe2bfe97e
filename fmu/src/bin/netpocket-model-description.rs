//! Prints the NetPocket FMU's modelDescription.xml (run by the packer).
use netpocket_fmi::Model;

fn main() {
    print!(
        "{}",
        netpocket::fmi_binding::NetPocket::description().to_xml()
    );
}

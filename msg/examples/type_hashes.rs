//! Prints `pkg/msg/Type RIHS01_…` for every generated message type, one a line: the hashes
//! `build.rs` computed. `tests/interop/test_type_hashes.py` compares them with the ones
//! rosidl wrote for the ROS 2 Jazzy wheels and for our interface packages.

use msg::RosMessage as _;

macro_rules! print_hash {
    ($t:ty, $name:expr) => {
        println!("{} {}", $name, <$t>::TYPE_HASH);
    };
}

fn main() {
    msg::for_each_message!(print_hash);
}

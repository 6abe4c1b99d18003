//! The `anseroids` command: the offline simulator's commands (`sim`, `field`), `launch` (a
//! fleet's whole ROS 2 node graph as child processes, recorded and judged) and `node` (one node
//! of the suite in this process; [`compose`]: several, on one DDS participant), and [`inproc`] (the graph's node logics in one thread on a
//! simulated clock). `main.rs` only calls [`cli::main`].

pub mod cli;
pub mod compose;
pub mod inproc;
pub mod launch;

//! The controller node over real iceoryx2 services, the test playing its peers: one test binary
//! for the three (each binary instantiates iceoryx2's generic ports anew, 35 s of a clean
//! build's CPU apiece). `no_alloc` stays a binary of its own: its counting allocator is global.

#[path = "../common/mod.rs"]
mod common;

mod ahead;
mod dropout;
mod injection;

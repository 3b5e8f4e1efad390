//! What the controller's tests share: the shipped config, and real iceoryx2 services with the
//! test playing mru-feeder, plant-process and the monitor around a `ControllerNode`.
#![allow(dead_code)]

use ahc_config::{ConfigDir, load_controller, load_plant};
use ahc_control::{Controller, StabilityPolicy};
use ahc_ipc::{Group, Pub, Sub};
use ahc_msg::{HeaveSample, PlantSample, Telemetry, ValveCommand};
use ahc_plant::Plant;
use rt_controller::Ports;

pub fn config() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"))
}

pub fn plant() -> Plant {
    load_plant(&config().plant_file()).unwrap()
}

/// A shipped controller by name, validated.
pub fn controller(name: &str) -> Controller {
    let cfg = config();
    load_controller(
        &cfg.resolve("controllers", name).unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap()
    .controller
}

/// The test's ends of the four topics; the node stays alive as long as this does.
pub struct Rig {
    pub group: Group,
    pub heave_pub: Pub<HeaveSample>,
    pub plant_pub: Pub<PlantSample>,
    pub cmd_sub: Sub<ValveCommand>,
    pub tel_sub: Sub<Telemetry>,
}

/// Services under a prefix of their own (`ahc-<tag>-<pid>`), and the controller's ports on them.
pub fn rig(tag: &str) -> (Rig, Ports) {
    let g = Group::join(&format!("ahc-{tag}-{}", std::process::id()), tag).unwrap();
    let (hs, ps, cs, ts) = (
        g.service::<HeaveSample>().unwrap(),
        g.service::<PlantSample>().unwrap(),
        g.service::<ValveCommand>().unwrap(),
        g.service::<Telemetry>().unwrap(),
    );
    let ports = Ports {
        heave: g.subscriber(&hs).unwrap(),
        plant: g.subscriber(&ps).unwrap(),
        cmd: g.publisher(&cs).unwrap(),
        tel: g.publisher(&ts).unwrap(),
    };
    let rig = Rig {
        heave_pub: g.publisher(&hs).unwrap(),
        plant_pub: g.publisher(&ps).unwrap(),
        cmd_sub: g.subscriber(&cs).unwrap(),
        tel_sub: g.subscriber(&ts).unwrap(),
        group: g,
    };
    (rig, ports)
}

/// A controller node over `ports` holding `bank` (the first active, primed at the plant's
/// equilibrium), with the run file's default staleness rule and no schedule.
pub fn node(bank: Vec<Controller>, plant: &Plant, ports: Ports) -> rt_controller::ControllerNode {
    let start = ahc_task::equilibrium_operating_point(plant);
    let cfg = rt_controller::TaskConfig::for_plant(plant, ahc_task::DEFAULT_STALE_TICKS);
    rt_controller::ControllerNode::new(bank, &start, ports, cfg, 0, vec![])
}

//! `ahc doctor`: is this machine fit for the 1 kHz group, and what to change if not.
//! `ahc clean`: removes what killed groups left in iceoryx2's folders.

use ahc_rt::doctor::{Finding, Verdict};
use anyhow::Result;

#[derive(clap::Args)]
pub struct DoctorArgs {}

#[derive(clap::Args)]
pub struct CleanArgs {}

/// One line on what was found (or removed).
pub fn describe_leftovers(l: &ahc_ipc::Leftovers, removed: bool) -> String {
    let verb = if removed { "removed" } else { "found" };
    let mut parts = Vec::new();
    if l.dead_nodes_cleaned > 0 {
        parts.push(format!(
            "the resources of {} dead node(s)",
            l.dead_nodes_cleaned
        ));
    }
    if l.dead_nodes_failed > 0 {
        parts.push(format!(
            "{} dead node(s) {}",
            l.dead_nodes_failed,
            if removed {
                "that could not be cleaned (lock held)"
            } else {
                "not cleaned yet"
            }
        ));
    }
    if !l.unfinished_services.is_empty() {
        let names: Vec<String> = l
            .unfinished_services
            .iter()
            .map(|(p, n)| n.clone().unwrap_or_else(|| p.display().to_string()))
            .collect();
        parts.push(format!(
            "{} unfinished service description(s) ({})",
            names.len(),
            names.join(", ")
        ));
    }
    if !l.empty_files.is_empty() {
        parts.push(format!("{} empty iceoryx2 file(s)", l.empty_files.len()));
    }
    if !l.orphaned_groups.is_empty() {
        parts.push(format!(
            "services of {} group(s) whose launcher is gone ({})",
            l.orphaned_groups.len(),
            l.orphaned_groups.join(", ")
        ));
    }
    if parts.is_empty() {
        "no stale iceoryx2 resources".into()
    } else {
        format!("{verb} {}", parts.join("; "))
    }
}

pub fn clean(_: CleanArgs) -> Result<()> {
    let l = ahc_ipc::scan_leftovers(true);
    println!("ahc clean: {}", describe_leftovers(&l, true));
    if l.dead_nodes_failed > 0 || !l.orphaned_groups.is_empty() {
        let g = &ahc_ipc::config().global;
        println!(
            "  what is left belongs to processes that may still be running (see `ahc doctor`); stop them, or remove the files in {} and /dev/shm ({}*) by hand",
            g.root_path(),
            g.prefix
        );
    }
    Ok(())
}

pub fn doctor(_: DoctorArgs) -> Result<()> {
    let findings = ahc_rt::doctor::machine_checks()
        .into_iter()
        .chain([iceoryx2_folder(), leftovers()])
        .chain(running_groups());
    let mut failed = false;
    for f in findings {
        println!("{}", f.text());
        failed |= f.failed();
    }
    if failed {
        anyhow::bail!("this machine cannot run the group as configured (see FAIL above)");
    }
    Ok(())
}

/// iceoryx2's folder: another user's makes every process fail.
fn iceoryx2_folder() -> Finding {
    match ahc_ipc::check_root_access() {
        Ok(dir) => Finding::new(
            Verdict::Ok,
            "iceoryx2 folder",
            format!("{} writable", dir.display()),
        ),
        Err(why) => Finding::new(Verdict::Fail, "iceoryx2 folder", why),
    }
}

/// Stale iceoryx2 resources (reported only: `ahc clean` removes them).
fn leftovers() -> Finding {
    let l = ahc_ipc::scan_leftovers(false);
    if l.is_empty() {
        Finding::new(Verdict::Ok, "iceoryx2 resources", "no stale ones")
    } else {
        Finding::new(
            Verdict::Warn,
            "iceoryx2 resources",
            describe_leftovers(&l, false),
        )
        .fix("`ahc clean` (ahc run does it too before it starts)")
    }
}

/// Groups running now (a second realtime group shares the pinned CPUs).
fn running_groups() -> Option<Finding> {
    let groups = ahc_ipc::running_groups();
    (!groups.is_empty()).then(|| {
        Finding::new(
            Verdict::Warn,
            "running groups",
            format!(
                "{}: a second realtime group shares the pinned CPUs (a killed one counts until `ahc clean`)",
                groups.join(", ")
            ),
        )
    })
}

//! `report.html`: `ahc sim` writes it, `ahc report` rewrites it; it is self-contained (no script,
//! nothing fetched), holds its charts and tables, and renders in headless Chromium (which
//! `.ci/run` installs).

mod common;

use common::*;
use std::path::Path;
use std::process::Command;

fn sim(out: &Path) -> String {
    let o = ahc()
        .args(["sim", "sea", "--duration", "40", "-o"])
        .arg(out)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    said
}

/// The page's structure: every chart, every table, nothing from outside.
fn check_page(html: &str) {
    assert!(html.starts_with("<!DOCTYPE html>"), "{}", &html[..80]);
    for what in [
        "heave, payout and load against time",
        "load error",
        "servo-valve current",
        "control-cylinder pressure difference",
        "winch speed",
        "winch-speed set-point: change from one tick to the next",
        "<h2>summary.json</h2>",
        "ζ = ",
    ] {
        assert!(html.contains(what), "'{what}' not in the page");
    }
    assert_eq!(html.matches("<svg").count(), html.matches("</svg>").count());
    assert!(html.matches("<svg").count() >= 5);
    // Self-contained: no script, no stylesheet or image fetched, no link out (the only URL is
    // the SVG namespace).
    for bad in ["<script", "src=", "<link", "href=", "@import", "url("] {
        assert!(!html.contains(bad), "'{bad}' in the page");
    }
    let urls = html.matches("http").count();
    assert_eq!(urls, html.matches("http://www.w3.org/2000/svg").count());
}

#[test]
fn ahc_sim_writes_a_self_contained_report_and_ahc_report_rewrites_it() {
    let dir = tmp("report");
    let out = dir.join("sea");
    let said = sim(&out);
    let page = out.join("report.html");
    assert!(
        said.contains(&format!("report: {}", page.display())),
        "{said}"
    );
    let html = std::fs::read_to_string(&page).unwrap();
    check_page(&html);
    // A simulation has no timing files: no timing section.
    assert!(!html.contains("timing by percentile"));
    std::fs::remove_file(&page).unwrap();
    let o = ahc().arg("report").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(&page).unwrap(), html);
    // A folder without a run in it is refused, naming the file.
    let o = ahc().arg("report").arg(&dir).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("summary.json"), "{err}");
}

#[test]
fn the_report_renders_in_headless_chromium() {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .expect("chromium is needed (.ci/run installs Debian's chromium)");
    let dir = tmp("report-chromium");
    let out = dir.join("sea");
    sim(&out);
    let page = out.join("report.html");
    let profile = dir.join("profile");
    let shot = dir.join("report.png");
    let headless = |extra: &[&str]| {
        Command::new(chromium)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--window-size=1100,4000",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(extra)
            .arg(format!("file://{}", page.display()))
            .output()
            .unwrap()
    };
    // The DOM after Chromium has parsed the page: the charts are SVG elements in it.
    let o = headless(&["--dump-dom"]);
    let dom = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        dom.matches("<svg").count() >= 5,
        "{}",
        &dom[..dom.len().min(500)]
    );
    assert!(dom.contains("<polyline"), "no curve drawn");
    // And a picture of it (looked at by eye once; here: it is a PNG of some substance).
    let o = headless(&[&format!("--screenshot={}", shot.display())]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(&shot).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 50_000,
        "{} bytes",
        png.len()
    );
}

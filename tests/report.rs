//! The report page of a shipped sweep, rendered by a real browser: Debian's
//! Chromium in headless mode lays it out, takes a screenshot and prints it
//! to PDF. `.ci/setup` installs `chromium`; without it this test fails and
//! says so.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn touchdown(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).args(args).output().unwrap();
    let log = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "touchdown {args:?}: {log}");
    log
}

fn chromium() -> PathBuf {
    for c in ["/usr/bin/chromium", "/usr/bin/chromium-browser"] {
        if Path::new(c).exists() {
            return PathBuf::from(c);
        }
    }
    panic!("this test needs Debian's chromium (apt-get install chromium; .ci/setup installs it)");
}

/// Runs headless Chromium on a page with `args`; returns stdout.
fn browse(page: &Path, profile: &Path, args: &[String]) -> String {
    let out = Command::new(chromium())
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `attr="value"` of the first `<tag ...>` in `html`.
fn attr(html: &str, tag: &str, name: &str) -> Option<String> {
    let start = html.find(&format!("<{tag}"))?;
    let open = &html[start..start + html[start..].find('>')?];
    let key = format!("{name}=\"");
    let at = open.find(&key)? + key.len();
    Some(open[at..at + open[at..].find('"')?].to_string())
}

#[test]
fn the_report_of_the_thesis_sweep_renders_in_chromium_with_the_summarys_verdicts() {
    let tmp = tempfile::tempdir().unwrap();
    let page = tmp.path().join("report.html");
    let sweep = root().join("results/sweep_thesis");
    let req = root().join("results/sweep_thesis_wing_area_m2_xld1.json");
    touchdown(&["report", sweep.to_str().unwrap(), req.to_str().unwrap(), "--out", page.to_str().unwrap()]);
    let html = std::fs::read_to_string(&page).unwrap();

    // Self-contained: nothing to fetch (the SVG namespace is a name, not a
    // request).
    for bad in ["src=", "href=", "<link", "<img", "@import", "url("] {
        assert!(!html.contains(bad), "the page refers outside itself: {bad}");
    }

    // The verdict counts are the summary's, read here straight from its JSON.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sweep.join("summary.json")).unwrap()).unwrap();
    let cases = summary["cases"].as_array().unwrap();
    let count = |v: &str| cases.iter().filter(|c| c["verdict"] == v).count().to_string();
    let tag = &html[html.find("id=\"verdicts\"").unwrap() - 30..];
    for v in ["feasible", "infeasible", "undecided"] {
        assert_eq!(attr(tag, "span", &format!("data-{v}")).unwrap(), count(v), "{v}");
    }
    assert!(html.contains(&format!("{} feasible, {} infeasible", count("feasible"), count("infeasible"))));
    assert_eq!(html.matches("<tr>").count(), cases.len() + 1, "one row per case and the header");

    // The same figures `touchdown plot` draws of these files, inline.
    let figs = tmp.path().join("figs");
    let log = touchdown(&[
        "plot",
        sweep.join("summary.json").to_str().unwrap(),
        req.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    let plotted = log.lines().filter(|l| l.ends_with(".svg")).count();
    assert!(plotted >= 2, "{log}");
    assert_eq!(html.matches("<figure").count(), plotted, "figures in the page and from plot");

    // Laid out by the browser: every figure drawn with a size, nothing
    // wider than the window.
    let profile = tmp.path().join("profile");
    let dom = browse(&page, &profile, &["--window-size=1280,1000".into(), "--dump-dom".into()]);
    let body = &dom[dom.find("<body").unwrap()..];
    assert_eq!(
        attr(body, "body", "data-figures").as_deref(),
        Some(plotted.to_string().as_str()),
        "{}",
        &body[..200]
    );
    assert_eq!(
        attr(body, "body", "data-drawn"),
        attr(body, "body", "data-figures"),
        "a figure without a size"
    );
    assert_eq!(attr(body, "body", "data-overflow").as_deref(), Some("0"), "content wider than the window");

    // A screenshot of the window's size and a PDF of at least one page.
    let shot = tmp.path().join("page.png");
    browse(&page, &profile, &["--window-size=1280,2000".into(), format!("--screenshot={}", shot.display())]);
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let (w, h) = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (1280, 2000));
    assert!(png.len() > 50_000, "a screenshot of {} bytes is nearly blank", png.len());
    let pdf_path = tmp.path().join("page.pdf");
    browse(
        &page,
        &profile,
        &["--no-pdf-header-footer".into(), format!("--print-to-pdf={}", pdf_path.display())],
    );
    let pdf = std::fs::read(&pdf_path).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    let text = String::from_utf8_lossy(&pdf);
    let pages = text.matches("/Type /Page").count() - text.matches("/Type /Pages").count();
    assert!(pages >= 2, "{pages} pages: the cases table and the figures need more than one A4 page");
}

#[test]
fn every_kind_of_file_has_a_page_and_a_foreign_file_is_not_replaced() {
    let tmp = tempfile::tempdir().unwrap();
    for (file, says) in [
        ("results/shuttle_sequential.json", "Limits and margins"),
        ("results/hl20_sequential.json", "data-verdict=\"infeasible\""),
        ("results/sweep_thesis_xld_min_s200.json", "Searched range"),
        ("results/compare_shuttle_sequential/comparison.json", "shooting"),
        ("results/dispersions/shuttle_merged_fly.json", "Limits the failed samples broke"),
    ] {
        let out = tmp.path().join("page.html");
        touchdown(&["report", root().join(file).to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let html = std::fs::read_to_string(&out).unwrap();
        assert!(html.contains(says), "{file}: the page does not say {says:?}");
        assert!(html.contains("<figure"), "{file}: no figure");
        // A dispersion page states the file's own count of landed samples.
        if file.contains("dispersions/") {
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(root().join(file)).unwrap()).unwrap();
            let p = &v["probability"];
            let says = format!("data-landed=\"{}\" data-samples=\"{}\"", p["landed"], p["samples"]);
            assert!(html.contains(&says), "{file}: the page does not say {says}");
        }
    }
    // A file this command did not write is refused, and kept.
    let other = tmp.path().join("notes.html");
    std::fs::write(&other, "<p>mine</p>").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(["report", root().join("results/shuttle_sequential.json").to_str().unwrap(), "--out"])
        .arg(&other)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not a touchdown report"));
    assert_eq!(std::fs::read_to_string(&other).unwrap(), "<p>mine</p>");
}

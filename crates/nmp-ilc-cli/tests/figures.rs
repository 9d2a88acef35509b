//! The figures of a run, read back from the SVG text the renderer writes (plotters' SVG backend: `<polyline>`
//! and `<circle>` for the data, black 1 px `<polyline>`s for the axes, `<rect>`s for a legend box, `<text>` for
//! the labels, the axis descriptions in the 22 px font, the tick labels right-aligned left of the y axis), for
//! every preset at 3 iterations: no legend box covers a plotted point or line, every axis has a label and,
//! where the plant declares it, its unit; a log axis spans at most 3x the data's range at each end; the
//! paper's six contract figures exist.

use std::collections::HashMap;

mod common;
use common::{run, text};

/// A number attribute of an SVG element.
fn attr(element: &str, name: &str) -> Option<f64> {
    attr_text(element, name)?.parse().ok()
}

fn attr_text<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = element.find(&key)? + key.len();
    let len = element[start..].find('"')?;
    Some(&element[start..start + len])
}

/// A text element: position, anchor, font size, rotated or not, content.
#[derive(Debug)]
struct Text {
    x: f64,
    y: f64,
    anchor: String,
    size: f64,
    rotated: bool,
    body: String,
}

/// What a figure's SVG draws.
#[derive(Debug, Default)]
struct Svg {
    /// Data polylines (not the black 1 px axes and ticks), outside legend boxes' glyphs.
    lines: Vec<Vec<(f64, f64)>>,
    /// Data markers (circle centres), outside legend glyphs.
    markers: Vec<(f64, f64)>,
    /// Legend boxes `[x0, y0, x1, y1]`.
    legends: Vec<[f64; 4]>,
    /// Plotting areas `[x0, y0, x1, y1]`, from the y and x axis lines, in order.
    panels: Vec<[f64; 4]>,
    texts: Vec<Text>,
}

fn points(element: &str) -> Vec<(f64, f64)> {
    attr_text(element, "points")
        .unwrap_or("")
        .split_whitespace()
        .filter_map(|p| {
            let (x, y) = p.split_once(',')?;
            Some((x.parse().ok()?, y.parse().ok()?))
        })
        .collect()
}

fn parse(svg: &str) -> Svg {
    let mut out = Svg::default();
    let mut y_axes = Vec::new();
    let mut x_axes = Vec::new();
    // After a legend box's background, its glyphs (until the next grid line starts another panel).
    let mut in_legend = false;
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        let end = rest.find('>').map_or(rest.len(), |e| e + 1);
        let element = &rest[..end];
        let after = &rest[end..];
        if element.starts_with("<polyline") {
            let pts = points(element);
            let axis = attr_text(element, "stroke") == Some("#000000") && attr(element, "stroke-width") == Some(1.0);
            if axis && pts.len() == 2 {
                let ((x0, y0), (x1, y1)) = (pts[0], pts[1]);
                if (x0 - x1).abs() < 0.5 && (y1 - y0).abs() > 50.0 {
                    y_axes.push((x0, y0.min(y1), y0.max(y1)));
                } else if (y0 - y1).abs() < 0.5 && (x1 - x0).abs() > 50.0 {
                    x_axes.push((x0.min(x1), x0.max(x1), y0));
                }
            } else if !axis && !in_legend {
                out.lines.push(pts);
            }
        } else if element.starts_with("<circle") {
            if !in_legend && let (Some(x), Some(y)) = (attr(element, "cx"), attr(element, "cy")) {
                out.markers.push((x, y));
            }
        } else if element.starts_with("<rect") {
            let (x, y) = (attr(element, "x").unwrap_or(0.0), attr(element, "y").unwrap_or(0.0));
            let (w, h) = (attr(element, "width").unwrap_or(0.0), attr(element, "height").unwrap_or(0.0));
            if attr(element, "opacity") == Some(0.85) && attr_text(element, "fill") == Some("#FFFFFF") {
                out.legends.push([x, y, x + w, y + h]);
                in_legend = true;
            }
        } else if element.starts_with("<line") {
            if attr(element, "opacity").is_some_and(|o| o < 0.5) {
                in_legend = false; // a grid line: the next panel's mesh
            }
        } else if element.starts_with("<text") {
            let body = after.split("</text>").next().unwrap_or("").trim();
            let body = [("&apos;", "'"), ("&quot;", "\""), ("&lt;", "<"), ("&gt;", ">"), ("&amp;", "&")]
                .iter()
                .fold(body.to_string(), |b, (from, to)| b.replace(from, to));
            out.texts.push(Text {
                x: attr(element, "x").unwrap_or(0.0),
                y: attr(element, "y").unwrap_or(0.0),
                anchor: attr_text(element, "text-anchor").unwrap_or("").to_string(),
                size: attr(element, "font-size").unwrap_or(0.0),
                rotated: element.contains("transform=\"rotate("),
                body,
            });
        }
        rest = after;
    }
    for ((x0, top, bottom), (_, x1, _)) in y_axes.into_iter().zip(x_axes) {
        out.panels.push([x0, top, x1, bottom]);
    }
    out
}

fn inside((x, y): (f64, f64), r: &[f64; 4]) -> bool {
    x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]
}

/// Whether segment a-b crosses rectangle r (sampled finely: the boxes are tens of pixels).
fn crosses(a: (f64, f64), b: (f64, f64), r: &[f64; 4]) -> bool {
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 0.5).ceil().max(1.0) as usize;
    (0..=steps).any(|i| {
        let u = i as f64 / steps as f64;
        inside((a.0 + u * (b.0 - a.0), a.1 + u * (b.1 - a.1)), r)
    })
}

/// The value of a log tick label: `10⁻³`, `2·10⁻³`.
fn log_label(s: &str) -> Option<f64> {
    let (mantissa, power) = match s.split_once('·') {
        Some((m, p)) => (m.parse::<f64>().ok()?, p),
        None => (1.0, s),
    };
    let exponent = power.strip_prefix("10")?;
    if exponent.is_empty() {
        return None;
    }
    let mut e = String::new();
    for c in exponent.chars() {
        e.push(match c {
            '⁻' => '-',
            '⁰' => '0',
            '¹' => '1',
            '²' => '2',
            '³' => '3',
            c @ '⁴'..='⁹' => char::from_digit(c as u32 - '⁴' as u32 + 4, 10)?,
            _ => return None,
        });
    }
    Some(mantissa * 10f64.powi(e.parse().ok()?))
}

/// The failures of one figure: legends over data, axes without labels or with the wrong unit, log axes too
/// wide. `units`: the quantity before " [" -> its unit; `strict`: every labelled quantity must be known.
fn check(name: &str, svg: &str, units: &HashMap<&str, &str>, strict: bool) -> Vec<String> {
    let s = parse(svg);
    let mut failures = Vec::new();
    if s.panels.is_empty() {
        failures.push(format!("{name}: no panel found"));
    }
    for (b, r) in s.legends.iter().enumerate() {
        if let Some(q) = s.markers.iter().chain(s.lines.iter().flatten()).find(|q| inside(**q, r)) {
            failures.push(format!("{name}: legend box {b} {r:?} contains the plotted point {q:?}"));
        } else if s.lines.iter().any(|l| l.windows(2).any(|w| crosses(w[0], w[1], r))) {
            failures.push(format!("{name}: a plotted line crosses legend box {b} {r:?}"));
        }
    }
    // Axis descriptions: the largest font below the captions' (22 px, drawn at 22 * 0.806 = 17.7).
    let descs: Vec<&Text> = s.texts.iter().filter(|t| (t.size - 17.74).abs() < 0.1).collect();
    let (ys, xs) = (descs.iter().filter(|t| t.rotated).count(), descs.iter().filter(|t| !t.rotated).count());
    if ys != s.panels.len() || xs != s.panels.len() {
        failures.push(format!("{name}: {} panels but {ys} y and {xs} x axis labels", s.panels.len()));
    }
    for t in &descs {
        let (quantity, unit) = match t.body.split_once(" [") {
            Some((q, u)) => (q.trim(), u.trim_end_matches(']').trim()),
            None => (t.body.trim(), ""),
        };
        if quantity.is_empty() {
            failures.push(format!("{name}: an empty axis label"));
        }
        match units.get(quantity) {
            Some(&want) if want != unit => {
                failures.push(format!("{name}: axis {:?} should have the unit [{want}]", t.body));
            }
            None if strict => failures.push(format!("{name}: axis {:?}: a quantity of unknown unit", t.body)),
            _ => {}
        }
    }
    // Log axes: the tick labels left of each panel's y axis.
    for p in &s.panels {
        let ticks: Vec<(f64, f64)> = s
            .texts
            .iter()
            .filter(|t| t.anchor == "end" && t.x < p[0] && p[0] - t.x < 30.0 && t.y >= p[1] - 1.0 && t.y <= p[3] + 1.0)
            .filter_map(|t| Some((t.y, log_label(&t.body)?.log10())))
            .collect();
        if ticks.len() < 2 {
            continue;
        }
        let (a, b) = (ticks[0], ticks[ticks.len() - 1]);
        let per_px = (b.1 - a.1) / (b.0 - a.0);
        let value = |y: f64| a.1 + (y - a.0) * per_px;
        let data: Vec<f64> = s
            .markers
            .iter()
            .chain(s.lines.iter().flatten())
            .filter(|q| inside(**q, &[p[0], p[1] - 2.0, p[2], p[3] + 2.0]))
            .map(|q| q.1)
            .collect();
        let (Some(top), Some(bottom)) = (data.iter().copied().reduce(f64::min), data.iter().copied().reduce(f64::max))
        else {
            continue;
        };
        let (lo, hi) = (value(p[3]), value(p[1]));
        let (data_lo, data_hi) = (value(bottom), value(top));
        let slack = 3f64.log10() + 0.02; // 3x, and a pixel or two of rounding
        if data_lo - lo > slack || hi - data_hi > slack {
            failures.push(format!(
                "{name}: a log axis 10^{lo:.2} .. 10^{hi:.2} for data 10^{data_lo:.2} .. 10^{data_hi:.2} (more than 3x)"
            ));
        }
    }
    failures
}

/// The units a preset declares, by the axis labels' quantities (`t` in s everywhere); `strict`: every axis's
/// quantity is among them or unitless.
fn units_of(preset: &str) -> (HashMap<&'static str, &'static str>, bool) {
    let mut u: HashMap<&str, &str> = HashMap::from([("t", "s"), ("iteration", ""), ("RMS over one period", "")]);
    let (output, rate, input, strict): (&[&str], &[&str], &str, bool) = match preset {
        "paper" => (&["x_c"], &["x_c_dot"], "N", true),
        "cart-pole-equations" | "double-cart-pole" => (&["x"], &["x_dot"], "N", false),
        "ip02" => (&["x"], &["x_dot"], "V", false),
        "furuta" | "furuta-rig" => (&["theta"], &["theta_dot"], "V", false),
        "quadruple-tank" => (&["h1", "h2"], &[], "V", false),
        _ => (&[], &[], "", false),
    };
    let unit: &'static str = match preset {
        "paper" | "cart-pole-equations" | "double-cart-pole" | "ip02" => "m",
        "furuta" | "furuta-rig" => "rad",
        "quadruple-tank" => "cm",
        _ => "",
    };
    if unit.is_empty() {
        return (u, strict);
    }
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    for &o in output {
        u.insert(o, unit);
        u.insert(leak(format!("{o}_d")), unit);
        u.insert(leak(format!("{o}_d'")), leak(format!("{unit}/s")));
        u.insert(leak(format!("{o}_d''")), leak(format!("{unit}/s²")));
    }
    for &r in rate {
        u.insert(r, leak(format!("{unit}/s")));
    }
    u.insert("x_e", unit);
    u.insert("‖x_e‖ per period", unit);
    if input.len() == 1 || input == "V" || input == "N" {
        u.insert("max |u|", input);
    }
    match preset {
        "quadruple-tank" => {
            for i in ["v1", "v2", "v_v1", "v_v2"] {
                u.insert(i, input);
            }
        }
        _ => {
            u.insert("u", input);
            u.insert("v", input);
        }
    }
    if preset == "paper" {
        u.extend([("theta", "rad"), ("theta_dot", "rad/s"), ("e_y", "m/s"), ("eps_1", "")]);
    }
    (u, strict)
}

const PRESETS: [&str; 8] =
    ["paper", "cart-pole-equations", "furuta", "double-cart-pole", "pvtol", "quadruple-tank", "ip02", "furuta-rig"];

/// Every run figure of every preset at 3 iterations passes [`check`]; the paper's six contract figures exist.
#[test]
fn run_figures_of_every_preset() {
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for preset in PRESETS {
        let out = tmp.path().join(preset);
        let o = run(&["run", "--preset", preset, "--iterations", "3", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let (units, strict) = units_of(preset);
        let mut svgs = 0;
        for entry in std::fs::read_dir(&out).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "svg") {
                svgs += 1;
                let name = format!("{preset}/{}", path.file_name().unwrap().to_string_lossy());
                failures.extend(check(&name, &std::fs::read_to_string(&path).unwrap(), &units, strict));
            }
        }
        assert_eq!(svgs, 7, "{preset}: 7 figures");
    }
    let paper = tmp.path().join("paper");
    for f in ["fig4-reference", "fig5-error", "fig6-cart", "fig7-pendulum", "fig8-inversion-feedforward", "convergence"]
    {
        for ext in ["svg", "png"] {
            assert!(paper.join(format!("{f}.{ext}")).is_file(), "paper: {f}.{ext} missing");
        }
    }
    for f in ["fig6-output", "fig7-states"] {
        assert!(tmp.path().join("furuta").join(format!("{f}.svg")).is_file(), "furuta: {f}.svg missing");
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

/// The checks fail where they should: a legend over a line, an axis without its unit, a log axis ten times
/// wider than its data (hand-written SVG in the renderer's form).
#[test]
fn the_checks_catch_broken_figures() {
    let axes = r##"<polyline fill="none" opacity="1" stroke="#000000" stroke-width="1" points="100,100 100,500 "/>
<polyline fill="none" opacity="1" stroke="#000000" stroke-width="1" points="100,500 900,500 "/>"##;
    let desc = |body: &str, rotated: bool| {
        let t = if rotated { r#" transform="rotate(270, 8, 300)""# } else { "" };
        format!(r#"<text x="8" y="300" text-anchor="middle" font-size="17.741935483870968"{t}>{body}</text>"#)
    };
    let tick = |y: u32, body: &str| {
        format!(r#"<text x="90" y="{y}" dy="0.5ex" text-anchor="end" font-size="16.1">{body}</text>"#)
    };
    let line = r##"<polyline fill="none" opacity="1" stroke="#1F77B4" stroke-width="2" points="120,300 880,300 "/>"##;
    let legend = r##"<line opacity="0.05" stroke="#000000" x1="0" y1="0" x2="0" y2="0"/>
<rect x="700" y="250" width="150" height="100" opacity="0.85" fill="#FFFFFF" stroke="none"/>"##;
    let units = HashMap::from([("x_c", "m"), ("t", "s")]);
    let fig = |y_label: &str, ticks: &str, extra: &str| {
        format!("{axes}{}{}{ticks}{line}{extra}", desc(y_label, true), desc("t [s]", false))
    };
    assert!(check("ok", &fig("x_c [m]", "", ""), &units, true).is_empty());
    let f = check("legend", &fig("x_c [m]", "", legend), &units, true);
    assert!(f.len() == 1 && f[0].contains("legend box"), "{f:?}");
    let f = check("unit", &fig("x_c", "", ""), &units, true);
    assert!(f.len() == 1 && f[0].contains("[m]"), "{f:?}");
    let f = check("unknown", &fig("q [m]", "", ""), &units, true);
    assert!(f.len() == 1 && f[0].contains("unknown unit"), "{f:?}");
    // The line at y = 300 is one value (10^-2 at 300); an axis 10^-3 .. 10^-1 over it is 10x wider at each end.
    let wide = format!("{}{}", tick(500, "10⁻³"), tick(100, "10⁻¹"));
    let f = check("log", &fig("x_c [m]", &wide, ""), &units, true);
    assert!(f.len() == 1 && f[0].contains("more than 3x"), "{f:?}");
    let snug = format!("{}{}", tick(500, "5·10⁻³"), tick(100, "2·10⁻²"));
    assert!(check("log", &fig("x_c [m]", &snug, ""), &units, true).is_empty());
    assert_eq!(log_label("2·10⁻³"), Some(2e-3));
    assert_eq!(log_label("10⁴"), Some(1e4));
    assert_eq!(log_label("0.5"), None);
}

#[test]
fn svg_parsing_sees_what_the_renderer_draws() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("paper");
    let o = run(&["run", "--preset", "paper", "--iterations", "2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let s = parse(&std::fs::read_to_string(out.join("convergence.svg")).unwrap());
    assert_eq!(s.panels.len(), 1, "{:?}", s.panels);
    assert_eq!(s.legends.len(), 1, "the convergence legend box");
    assert!(s.markers.len() >= 4, "two curves of two points: {:?}", s.markers);
    let s = parse(&std::fs::read_to_string(out.join("fig6-cart.svg")).unwrap());
    assert_eq!(s.panels.len(), 2);
}

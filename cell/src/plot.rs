//! SVG figures of a run, written by `sortcell run` to its output folder.
//!
//! - [`stress_strain_svg`]: one panel per class, every recorded squeeze of that class as a
//!   stress/strain line (compression and release).
//! - [`plane_svg`]: the study's 2-D discrimination figure: every object on the Hunt-Crossley
//!   K-eta plane (log-log), coloured by the class the cell gave it, with the policy's class
//!   boxes drawn behind. For a device that measures no eta (the RG6) the plane is K-n
//!   ([`Plane`]).
//!
//! Pure functions from data to SVG text (no I/O, no font files: SVG `<text>` is rendered by the
//! viewer). [`Axis`] maps data to pixels, linear or logarithmic, and draws its own ticks.

use std::fmt::Write;

/// One squeeze's curve for the stress/strain figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub class: String,
    pub strain: Vec<f64>,
    pub stress_pa: Vec<f64>,
}

/// The discrimination plane: Hunt-Crossley K against eta, or against n where no eta was
/// measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    KEta,
    KN,
}

impl Plane {
    /// The feature on the vertical axis.
    pub fn y_feature(self) -> skills::policy::Feature {
        match self {
            Plane::KEta => skills::policy::Feature::HcEtaPaS,
            Plane::KN => skills::policy::Feature::HcN,
        }
    }

    /// The figure's file name in a run's output folder.
    pub fn file_name(self) -> &'static str {
        match self {
            Plane::KEta => "k_eta.svg",
            Plane::KN => "k_n.svg",
        }
    }

    fn title(self) -> &'static str {
        match self {
            Plane::KEta => "K-eta plane",
            Plane::KN => "K-n plane (no eta measured)",
        }
    }

    fn y_label(self) -> &'static str {
        match self {
            Plane::KEta => "Hunt-Crossley eta [Pa s]",
            Plane::KN => "Hunt-Crossley n [-]",
        }
    }
}

/// One object on the plane.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanePoint {
    /// The class the cell gave the object.
    pub class: String,
    /// Whether that class was the expected one (drawn as a filled dot; wrong ones as a cross).
    pub correct: bool,
    pub k_pa: f64,
    /// eta (Pa s) or n, as the plane says.
    pub y: f64,
}

/// A policy box on the plane; `None` bounds extend to the edge of the plot.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassBox {
    pub class: String,
    pub k_pa: (Option<f64>, Option<f64>),
    pub y: (Option<f64>, Option<f64>),
    /// The box's ranges on other features (`hc_n [1.45, inf)`): boxes that overlap on the
    /// plane are told apart by these.
    pub also: Vec<String>,
}

const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
];

/// The policy's boxes projected on `plane`: one box per match box that names `hc_k_pa` or the
/// plane's other feature (a feature it does not name spans the whole axis).
pub fn class_boxes(policy: &skills::policy::Policy, plane: Plane) -> Vec<ClassBox> {
    use skills::policy::Feature;
    let y_feature = plane.y_feature();
    let mut boxes = Vec::new();
    for class in policy.classes() {
        for b in class.boxes() {
            let (k, y) = (b.range(Feature::HcKPa), b.range(y_feature));
            if k.is_none() && y.is_none() {
                continue;
            }
            let also = b
                .ranges()
                .iter()
                .filter(|(f, _)| **f != Feature::HcKPa && **f != y_feature)
                .map(|(f, r)| format!("{f} {r}"))
                .collect();
            boxes.push(ClassBox {
                class: class.id().to_string(),
                k_pa: k.map_or((None, None), |r| (r.min(), r.max())),
                y: y.map_or((None, None), |r| (r.min(), r.max())),
                also,
            });
        }
    }
    boxes
}

/// A stable colour per class name: classes are sorted, and each gets a palette entry.
fn colour_of(classes: &[String], class: &str) -> &'static str {
    let index = classes.iter().position(|c| c == class).unwrap_or(0);
    PALETTE[index % PALETTE.len()]
}

fn sorted_classes<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut classes: Vec<String> = names.map(str::to_owned).collect();
    classes.sort();
    classes.dedup();
    classes
}

/// A data-to-pixel mapping along one axis.
#[derive(Clone, Copy, Debug)]
struct Axis {
    lo: f64,
    hi: f64,
    px_lo: f64,
    px_hi: f64,
    log: bool,
}

impl Axis {
    fn new(lo: f64, hi: f64, px_lo: f64, px_hi: f64, log: bool) -> Axis {
        let (lo, hi) = if log {
            (
                lo.max(f64::MIN_POSITIVE).log10(),
                hi.max(f64::MIN_POSITIVE).log10(),
            )
        } else {
            (lo, hi)
        };
        // A degenerate range still maps to the middle of the axis.
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, lo + 0.5)
        };
        Axis {
            lo,
            hi,
            px_lo,
            px_hi,
            log,
        }
    }

    fn px(&self, value: f64) -> f64 {
        let v = if self.log {
            value.max(f64::MIN_POSITIVE).log10()
        } else {
            value
        };
        let t = ((v - self.lo) / (self.hi - self.lo)).clamp(-0.05, 1.05);
        self.px_lo + t * (self.px_hi - self.px_lo)
    }

    /// Tick values: decades on a log axis, about five round steps on a linear one.
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let first = self.lo.ceil() as i32;
            let last = self.hi.floor() as i32;
            return (first..=last).map(|e| 10f64.powi(e)).collect();
        }
        let raw = (self.hi - self.lo) / 5.0;
        let magnitude = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * magnitude)
            .find(|s| *s >= raw)
            .unwrap_or(raw);
        let mut ticks = Vec::new();
        let mut t = (self.lo / step).ceil() * step;
        while t <= self.hi + step * 1e-9 {
            ticks.push(t);
            t += step;
        }
        ticks
    }
}

fn fmt_tick(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude >= 1e4 || (magnitude > 0.0 && magnitude < 1e-2) {
        format!("{value:.0e}")
    } else if magnitude >= 10.0 || value.fract() == 0.0 {
        format!("{value:.0}")
    } else {
        format!("{value:.2}")
    }
}

/// Draws the frame, ticks and labels of a panel.
fn axes(svg: &mut String, x: &Axis, y: &Axis, x_label: &str, y_label: &str, title: &str) {
    let (x0, x1, y0, y1) = (x.px_lo, x.px_hi, y.px_lo, y.px_hi);
    let _ = writeln!(
        svg,
        r##"<rect x="{x0:.1}" y="{y1:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#333"/>"##,
        x1 - x0,
        y0 - y1
    );
    for t in x.ticks() {
        let px = x.px(t);
        let _ = writeln!(
            svg,
            r##"<line x1="{px:.1}" y1="{y0:.1}" x2="{px:.1}" y2="{:.1}" stroke="#333"/><text x="{px:.1}" y="{:.1}" font-size="10" text-anchor="middle">{}</text>"##,
            y0 + 4.0,
            y0 + 15.0,
            fmt_tick(t)
        );
    }
    for t in y.ticks() {
        let py = y.px(t);
        let _ = writeln!(
            svg,
            r##"<line x1="{:.1}" y1="{py:.1}" x2="{x0:.1}" y2="{py:.1}" stroke="#333"/><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="end">{}</text>"##,
            x0 - 4.0,
            x0 - 6.0,
            py + 3.5,
            fmt_tick(t)
        );
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{x_label}</text>"#,
        (x0 + x1) / 2.0,
        y0 + 30.0
    );
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle" transform="rotate(-90 {:.1} {:.1})">{y_label}</text>"#,
        x0 - 42.0,
        (y0 + y1) / 2.0,
        x0 - 42.0,
        (y0 + y1) / 2.0
    );
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-size="12" font-weight="bold" text-anchor="middle">{}</text>"#,
        (x0 + x1) / 2.0,
        y1 - 8.0,
        escape(title)
    );
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn header(width: f64, height: f64) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    )
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The stress/strain figure: one panel per class (sorted by name), stress in kPa.
pub fn stress_strain_svg(curves: &[Curve]) -> String {
    let classes = sorted_classes(curves.iter().map(|c| c.class.as_str()));
    if classes.is_empty() {
        let mut svg = header(760.0, 80.0);
        let _ = writeln!(
            svg,
            r#"<text x="20" y="40" font-size="14">no squeezes in this run: objects already in the journal are not squeezed again (--fresh starts a new journal)</text>"#
        );
        svg.push_str("</svg>\n");
        return svg;
    }
    let (panel_w, panel_h, margin) = (320.0, 260.0, 60.0);
    let columns = classes.len().clamp(1, 3);
    let rows = classes.len().div_ceil(columns).max(1);
    let width = columns as f64 * (panel_w + margin) + margin;
    let height = rows as f64 * (panel_h + margin) + margin;
    let mut svg = header(width, height);
    for (index, class) in classes.iter().enumerate() {
        let left = margin + (index % columns) as f64 * (panel_w + margin);
        let top = margin + (index / columns) as f64 * (panel_h + margin);
        let members: Vec<&Curve> = curves.iter().filter(|c| &c.class == class).collect();
        let strain = finite_range(members.iter().flat_map(|c| c.strain.iter().copied()));
        let stress = finite_range(
            members
                .iter()
                .flat_map(|c| c.stress_pa.iter().map(|s| s / 1e3)),
        );
        let (s_lo, s_hi) = strain.unwrap_or((0.0, 1.0));
        let (p_lo, p_hi) = stress.unwrap_or((0.0, 1.0));
        let x = Axis::new(s_lo.min(0.0), s_hi, left, left + panel_w, false);
        let y = Axis::new(p_lo.min(0.0), p_hi, top + panel_h, top, false);
        let title = format!("{class} ({} squeezes)", members.len());
        axes(&mut svg, &x, &y, "strain [-]", "stress [kPa]", &title);
        let colour = colour_of(&classes, class);
        for curve in members {
            let mut points = String::new();
            for (e, s) in curve.strain.iter().zip(&curve.stress_pa) {
                if e.is_finite() && s.is_finite() {
                    let _ = write!(points, "{:.1},{:.1} ", x.px(*e), y.px(s / 1e3));
                }
            }
            let _ = writeln!(
                svg,
                r#"<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="1" stroke-opacity="0.6"/>"#
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}

/// The K-eta plane (log-log): policy boxes, then every object, with a legend.
pub fn plane_svg(points: &[PlanePoint], boxes: &[ClassBox], plane: Plane) -> String {
    let classes = sorted_classes(
        points
            .iter()
            .map(|p| p.class.as_str())
            .chain(boxes.iter().map(|b| b.class.as_str())),
    );
    let (left, top, w, h) = (80.0, 40.0, 560.0, 420.0);
    let mut svg = header(left + w + 170.0, top + h + 60.0);
    let plotted: Vec<&PlanePoint> = points
        .iter()
        .filter(|p| p.k_pa > 0.0 && p.y > 0.0 && p.k_pa.is_finite() && p.y.is_finite())
        .collect();
    let bounds = |f: fn(&ClassBox) -> (Option<f64>, Option<f64>)| {
        boxes.iter().flat_map(move |b| {
            let (lo, hi) = f(b);
            lo.into_iter().chain(hi)
        })
    };
    let k_range = finite_range(
        plotted
            .iter()
            .map(|p| p.k_pa)
            .chain(bounds(|b| b.k_pa))
            .filter(|v| *v > 0.0),
    )
    .unwrap_or((1e3, 1e6));
    let y_range = finite_range(
        plotted
            .iter()
            .map(|p| p.y)
            .chain(bounds(|b| b.y))
            .filter(|v| *v > 0.0),
    )
    .unwrap_or(match plane {
        Plane::KEta => (1e2, 1e6),
        Plane::KN => (0.1, 10.0),
    });
    let x = Axis::new(k_range.0 / 2.0, k_range.1 * 2.0, left, left + w, true);
    let y = Axis::new(y_range.0 / 2.0, y_range.1 * 2.0, top + h, top, true);
    // Bottom-left corners labelled so far, to stack the labels of boxes that share one.
    let mut corners: Vec<(f64, f64)> = Vec::new();
    for b in boxes {
        let colour = colour_of(&classes, &b.class);
        let x0 = b.k_pa.0.map_or(left, |v| x.px(v));
        let x1 = b.k_pa.1.map_or(left + w, |v| x.px(v));
        let y0 = b.y.0.map_or(top + h, |v| y.px(v));
        let y1 = b.y.1.map_or(top, |v| y.px(v));
        let _ = writeln!(
            svg,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}" fill-opacity="0.12" stroke="{colour}" stroke-dasharray="4 3"/>"#,
            x0.min(x1),
            y0.min(y1),
            (x1 - x0).abs(),
            (y1 - y0).abs()
        );
        // The class and its other ranges, inside the box's bottom-left corner (stacked upwards
        // where boxes share the corner).
        let label = std::iter::once(b.class.clone())
            .chain(b.also.iter().cloned())
            .collect::<Vec<_>>()
            .join(", ");
        let corner = (x0.min(x1), y0.max(y1));
        let below = corners
            .iter()
            .filter(|c| (c.0 - corner.0).abs() < 1.0 && (c.1 - corner.1).abs() < 1.0)
            .count();
        corners.push(corner);
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="9" fill="{colour}">{}</text>"#,
            corner.0 + 3.0,
            corner.1 - 4.0 - 11.0 * below as f64,
            escape(&label)
        );
    }
    axes(
        &mut svg,
        &x,
        &y,
        "Hunt-Crossley K [Pa]",
        plane.y_label(),
        &match points.len() - plotted.len() {
            0 => format!("{} ({} objects)", plane.title(), plotted.len()),
            off => format!(
                "{} ({} objects; {off} without positive values are off the log axes)",
                plane.title(),
                plotted.len()
            ),
        },
    );
    for p in &plotted {
        let colour = colour_of(&classes, &p.class);
        let (px, py) = (x.px(p.k_pa), y.px(p.y));
        if p.correct {
            let _ = writeln!(
                svg,
                r#"<circle cx="{px:.1}" cy="{py:.1}" r="3" fill="{colour}" fill-opacity="0.8"/>"#
            );
        } else {
            let _ = writeln!(
                svg,
                r#"<path d="M{:.1},{:.1}L{:.1},{:.1}M{:.1},{:.1}L{:.1},{:.1}" stroke="{colour}" stroke-width="2"/>"#,
                px - 4.0,
                py - 4.0,
                px + 4.0,
                py + 4.0,
                px - 4.0,
                py + 4.0,
                px + 4.0,
                py - 4.0
            );
        }
    }
    for (i, class) in classes.iter().enumerate() {
        let ly = top + 10.0 + i as f64 * 18.0;
        let _ = writeln!(
            svg,
            r#"<circle cx="{:.1}" cy="{ly:.1}" r="4" fill="{}"/><text x="{:.1}" y="{:.1}" font-size="11">{}</text>"#,
            left + w + 20.0,
            colour_of(&classes, class),
            left + w + 30.0,
            ly + 4.0,
            escape(class)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn linear_axis_maps_ends_and_ticks_are_round() {
        let axis = Axis::new(0.0, 1.0, 100.0, 200.0, false);
        assert_eq!(axis.px(0.0), 100.0);
        assert_eq!(axis.px(1.0), 200.0);
        assert_eq!(axis.px(0.5), 150.0);
        let ticks = axis.ticks();
        assert_eq!(ticks.len(), 6, "{ticks:?}");
        assert!((ticks[1] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn log_axis_maps_decades_evenly() {
        let axis = Axis::new(1e3, 1e5, 0.0, 100.0, true);
        assert!((axis.px(1e4) - 50.0).abs() < 1e-9);
        assert_eq!(axis.ticks(), vec![1e3, 1e4, 1e5]);
    }

    #[test]
    fn stress_strain_has_one_panel_and_line_per_class_and_curve() {
        let curves = vec![
            Curve {
                class: "paper".into(),
                strain: vec![0.0, 0.1, 0.2],
                stress_pa: vec![0.0, 1e3, 2e3],
            },
            Curve {
                class: "paper".into(),
                strain: vec![0.0, 0.2],
                stress_pa: vec![0.0, 3e3],
            },
            Curve {
                class: "metal".into(),
                strain: vec![0.0, 0.3],
                stress_pa: vec![0.0, 3e4],
            },
        ];
        let svg = stress_strain_svg(&curves);
        assert!(svg.starts_with("<svg"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<polyline").count(), 3);
        assert!(svg.contains("paper (2 squeezes)"));
        assert!(svg.contains("metal (1 squeezes)"));
    }

    #[test]
    fn a_run_without_squeezes_says_why() {
        let svg = stress_strain_svg(&[]);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("already in the journal") && svg.contains("--fresh"));
    }

    #[test]
    fn the_plane_draws_boxes_points_and_marks_wrong_ones() {
        let points = vec![
            PlanePoint {
                class: "paper".into(),
                correct: true,
                k_pa: 15e3,
                y: 27e3,
            },
            PlanePoint {
                class: "plastic".into(),
                correct: false,
                k_pa: 18e3,
                y: 1.5e3,
            },
            PlanePoint {
                class: "unknown".into(),
                correct: false,
                k_pa: f64::NAN,
                y: 1.0,
            },
        ];
        let boxes = vec![ClassBox {
            class: "paper".into(),
            k_pa: (Some(1e4), Some(1.6e4)),
            y: (Some(1e4), None),
            also: vec!["hc_n [0.15, 0.58]".into()],
        }];
        let svg = plane_svg(&points, &boxes, Plane::KEta);
        assert_eq!(svg.matches("stroke-dasharray").count(), 1);
        assert!(
            svg.contains(">paper, hc_n [0.15, 0.58]</text>"),
            "the box is labelled"
        );
        assert_eq!(
            svg.matches("<path").count(),
            1,
            "one wrong point drawn as a cross"
        );
        assert!(
            svg.contains("K-eta plane (2 objects; 1 without positive values are off the log axes)"),
            "the NaN point is left out, and counted"
        );
    }
}

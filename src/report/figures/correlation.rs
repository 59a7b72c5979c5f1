//! The correlation matrix of the fitted parameters as a heat map.

use crate::report::data::ReportData;
use crate::report::kit::axes::{Area, Backend, Drawn};
use crate::report::kit::frame::{frame, note, text_style, MARGIN};
use crate::report::kit::style::{self, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub(super) fn correlation<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let body = frame(area, title, &[])?;
    let names = &d.fit.correlation.names;
    let m = &d.fit.correlation.matrix;
    let n = names.len();
    if n == 0 {
        return note(&body, "", "no correlation matrix (no free parameters)");
    }
    let (w, h) = body.dim_in_pixel();
    let lf: TextStyle = font(style::TICK_PX).into();
    let mut label_w = 0i32;
    for s in names {
        label_w = label_w.max(body.estimate_text_size(s, &lf)?.0 as i32);
    }
    let left = MARGIN + label_w + 10;
    let bar_w = 120;
    let bottom = label_w + 20;
    let cell = ((w as i32 - left - bar_w - MARGIN) / n as i32)
        .min((h as i32 - bottom - 10) / n as i32)
        .max(4);
    let top = 4;
    for i in 0..n {
        for j in 0..n {
            let r = m
                .get(i)
                .and_then(|row| row.get(j))
                .copied()
                .unwrap_or(f64::NAN);
            let (x0, y0) = (left + j as i32 * cell, top + i as i32 * cell);
            body.draw(&Rectangle::new(
                [(x0, y0), (x0 + cell, y0 + cell)],
                fill(style::diverging(r)),
            ))?;
            if cell >= 26 && r.is_finite() {
                let c = if r.abs() > 0.6 {
                    &style::PAPER
                } else {
                    &style::INK
                };
                let px = (style::NOTE_PX).min(cell as f64 * 0.42);
                body.draw(&Text::new(
                    format!("{r:.2}"),
                    (x0 + cell / 2, y0 + cell / 2),
                    font(px).color(c).pos(Pos::new(HPos::Center, VPos::Center)),
                ))?;
            }
        }
    }
    // Cell borders, opaque light grey.
    for k in 0..=n as i32 {
        let p = k * cell;
        body.draw(&PathElement::new(
            vec![(left, top + p), (left + n as i32 * cell, top + p)],
            stroke(style::GRID_BOLD, 1),
        ))?;
        body.draw(&PathElement::new(
            vec![(left + p, top), (left + p, top + n as i32 * cell)],
            stroke(style::GRID_BOLD, 1),
        ))?;
    }
    for (i, s) in names.iter().enumerate() {
        let c = i as i32 * cell + cell / 2;
        body.draw(&Text::new(
            s.clone(),
            (left - 8, top + c),
            text_style(style::TICK_PX, &style::INK, HPos::Right, VPos::Center),
        ))?;
        body.draw(&Text::new(
            s.clone(),
            (left + c, top + n as i32 * cell + 8),
            font(style::TICK_PX)
                .color(&style::INK)
                .transform(FontTransform::Rotate270)
                .pos(Pos::new(HPos::Right, VPos::Center)),
        ))?;
    }
    // Colour bar.
    let bx = left + n as i32 * cell + 30;
    let bh = (n as i32 * cell).min(600);
    let steps = 100;
    for k in 0..steps {
        let r = 1.0 - 2.0 * (k as f64 + 0.5) / steps as f64;
        let y0 = top + k * bh / steps;
        let y1 = top + (k + 1) * bh / steps;
        body.draw(&Rectangle::new(
            [(bx, y0), (bx + 24, y1)],
            fill(style::diverging(r)),
        ))?;
    }
    body.draw(&Rectangle::new(
        [(bx, top), (bx + 24, top + bh)],
        stroke(style::INK, 1),
    ))?;
    for (k, label) in ["+1", "0", "-1"].iter().enumerate() {
        body.draw(&Text::new(
            label.to_string(),
            (bx + 32, top + k as i32 * bh / 2),
            text_style(style::TICK_PX, &style::INK, HPos::Left, VPos::Center),
        ))?;
    }
    Ok(())
}

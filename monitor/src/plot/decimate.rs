//! Min/max decimation: a line of 90 000 points (3 kHz for 30 s) drawn into 700 pixel columns
//! looks the same as its smallest and largest point per column, joined in time order, so a
//! one-cycle spike survives and the SVG stays small.
//!
//! ```
//! use frictionmon::plot::decimate;
//! // 1000 points in [0, 1), one spike at x = 0.5.
//! let pts: Vec<(f64, f64)> = (0..1000)
//!     .map(|i| (i as f64 / 1000.0, if i == 500 { 9.0 } else { 0.0 }))
//!     .collect();
//! let d = decimate(&pts, 0.0, 1.0, 10);
//! assert!(d.len() <= 20);
//! assert!(d.contains(&(0.5, 9.0)));
//! ```

/// Of the points of each of `columns` equal slices of `[x0, x1]`, the one with the smallest and
/// the one with the largest y, in their original order (one point where they are the same);
/// points outside `[x0, x1]` go to the first or last column. `points` must be sorted by x
/// (time); they come back unchanged when there are at most two per column. Non-finite points
/// are dropped.
pub fn decimate(points: &[(f64, f64)], x0: f64, x1: f64, columns: usize) -> Vec<(f64, f64)> {
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let columns = columns.max(1);
    let span = x1 - x0;
    if points.len() <= 2 * columns || span.is_nan() || span <= 0.0 {
        return points.iter().filter(finite).copied().collect();
    }
    let column = |x: f64| (((x - x0) / span * columns as f64) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(2 * columns + 2);
    // (index of the smallest, index of the largest) of the current column.
    let mut current: Option<(usize, usize, usize)> = None;
    let flush = |out: &mut Vec<(f64, f64)>, lo: usize, hi: usize| {
        let (a, b) = (lo.min(hi), lo.max(hi));
        out.push(points[a]);
        if b != a {
            out.push(points[b]);
        }
    };
    for (i, p) in points.iter().enumerate() {
        if !finite(&p) {
            continue;
        }
        let c = column(p.0);
        match &mut current {
            Some((col, lo, hi)) if *col == c => {
                if p.1 < points[*lo].1 {
                    *lo = i;
                }
                if p.1 > points[*hi].1 {
                    *hi = i;
                }
            }
            _ => {
                if let Some((_, lo, hi)) = current {
                    flush(&mut out, lo, hi);
                }
                current = Some((c, i, i));
            }
        }
    }
    if let Some((_, lo, hi)) = current {
        flush(&mut out, lo, hi);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_minimum_and_the_maximum_of_each_column_in_time_order() {
        // 4 columns of 100 points: a dip then a spike in column 1, a spike then a dip in 2.
        let mut pts: Vec<(f64, f64)> = (0..400).map(|i| (i as f64, (i % 7) as f64)).collect();
        pts[110].1 = -50.0;
        pts[190].1 = 80.0;
        pts[210].1 = 90.0;
        pts[290].1 = -60.0;
        let d = decimate(&pts, 0.0, 400.0, 4);
        assert_eq!(
            d,
            vec![
                (0.0, 0.0),
                (6.0, 6.0),
                (110.0, -50.0),
                (190.0, 80.0),
                (210.0, 90.0),
                (290.0, -60.0),
                (300.0, 6.0),
                (301.0, 0.0),
            ]
        );
    }

    #[test]
    fn few_points_come_back_unchanged_and_non_finite_ones_are_dropped() {
        let pts = vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)];
        assert_eq!(decimate(&pts, 0.0, 2.0, 10), vec![(0.0, 1.0), (2.0, 3.0)]);
        let flat: Vec<(f64, f64)> = (0..1000).map(|i| (i as f64, 2.0)).collect();
        let d = decimate(&flat, 0.0, 1000.0, 10);
        assert_eq!(d.len(), 10, "a constant column is one point");
        assert!(d.iter().all(|p| p.1 == 2.0));
    }
}

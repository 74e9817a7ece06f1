//! The hypervolume indicator (Zitzler & Thiele 1998): the volume of objective space dominated by a set of
//! points and bounded by a reference point, all objectives minimized. Exact, by slicing along the last
//! objective down to a sweep in two dimensions (O(n log n) in 2-D, O(n^2 log n) in 3-D).

/// The hypervolume of `points` with respect to `reference`. Points that do not strictly dominate the
/// reference point in every objective contribute nothing.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    let inside: Vec<Vec<f64>> = points
        .iter()
        .filter(|p| p.len() == reference.len() && p.iter().zip(reference).all(|(x, r)| x < r))
        .cloned()
        .collect();
    volume(inside, reference)
}

fn volume(mut points: Vec<Vec<f64>>, reference: &[f64]) -> f64 {
    let m = reference.len();
    if points.is_empty() {
        return 0.0;
    }
    match m {
        1 => reference[0] - points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
        2 => {
            points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
            let mut area = 0.0;
            let mut lowest = reference[1];
            // Sweep by increasing f1: each point that lowers the staircase adds the strip below it.
            for p in &points {
                if p[1] < lowest {
                    area += (reference[0] - p[0]) * (lowest - p[1]);
                    lowest = p[1];
                }
            }
            area
        }
        _ => {
            // Slices between consecutive values of the last objective: each slice's cross-section is the
            // (m-1)-dimensional hypervolume of the points at or below it.
            points.sort_by(|a, b| a[m - 1].total_cmp(&b[m - 1]));
            let mut total = 0.0;
            for i in 0..points.len() {
                let top = points.get(i + 1).map_or(reference[m - 1], |q| q[m - 1]);
                let depth = top - points[i][m - 1];
                if depth <= 0.0 {
                    continue;
                }
                let section: Vec<Vec<f64>> =
                    points[..=i].iter().map(|p| p[..m - 1].to_vec()).collect();
                total += depth * volume(section, &reference[..m - 1]);
            }
            total
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_dimensional_staircase() {
        // Reference (4, 4); points (1, 3), (2, 2), (3, 1): 3*1 + 2*1 + 1*1 = 6.
        let points = vec![vec![1.0, 3.0], vec![2.0, 2.0], vec![3.0, 1.0]];
        assert_eq!(hypervolume(&points, &[4.0, 4.0]), 6.0);
        // A dominated point and one outside the reference box change nothing.
        let mut more = points.clone();
        more.push(vec![3.0, 3.0]);
        more.push(vec![0.5, 5.0]);
        assert_eq!(hypervolume(&more, &[4.0, 4.0]), 6.0);
        assert_eq!(hypervolume(&[], &[1.0, 1.0]), 0.0);
    }

    #[test]
    fn three_dimensional_boxes() {
        // One point: a box.
        assert_eq!(hypervolume(&[vec![0.0, 0.0, 0.0]], &[2.0, 3.0, 4.0]), 24.0);
        // Reference (1, 1, 3): (0, 0, 2) dominates a box of 1*1*1 = 1, (0.5, 0.5, 0) one of 0.5*0.5*3 = 0.75,
        // and the two overlap in 0.5*0.5*1 = 0.25: 1.5 in all.
        let v = hypervolume(
            &[vec![0.0, 0.0, 2.0], vec![0.5, 0.5, 0.0]],
            &[1.0, 1.0, 3.0],
        );
        assert!((v - 1.5).abs() < 1e-15, "{v}");
    }
}

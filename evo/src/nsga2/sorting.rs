//! Deb's constrained domination, fast non-dominated sorting and the crowding distance (Deb, Pratap, Agarwal &
//! Meyarivan 2002, "A fast and elitist multiobjective genetic algorithm: NSGA-II", sections III.A, III.B and
//! VI).

use std::cmp::Ordering;

/// Pareto dominance of two objective vectors (all minimized): `Less` if `a` dominates `b` (no worse in every
/// objective, better in one), `Greater` if `b` dominates `a`, `Equal` if neither does.
pub fn pareto_compare(a: &[f64], b: &[f64]) -> Ordering {
    let mut a_better = false;
    let mut b_better = false;
    for (x, y) in a.iter().zip(b) {
        if x < y {
            a_better = true;
        } else if y < x {
            b_better = true;
        }
    }
    match (a_better, b_better) {
        (true, false) => Ordering::Less,
        (false, true) => Ordering::Greater,
        _ => Ordering::Equal,
    }
}

/// The fronts of fast non-dominated sorting: `fronts[0]` holds the indices of the non-dominated points,
/// `fronts[1]` those dominated only by points of `fronts[0]`, and so on. Indices within a front are in
/// increasing order.
pub fn non_dominated_fronts(points: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let n = points.len();
    let mut dominated_by_me: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut domination_count = vec![0usize; n];
    for i in 0..n {
        for j in i + 1..n {
            match pareto_compare(&points[i], &points[j]) {
                Ordering::Less => {
                    dominated_by_me[i].push(j);
                    domination_count[j] += 1;
                }
                Ordering::Greater => {
                    dominated_by_me[j].push(i);
                    domination_count[i] += 1;
                }
                Ordering::Equal => {}
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| domination_count[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominated_by_me[i] {
                domination_count[j] -= 1;
                if domination_count[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(current);
        current = next;
    }
    fronts
}

/// Crowding distance of every point of one front: infinite for the extreme points of each objective, else
/// the sum over objectives of the normalized distance between its two neighbours, divided by the number of
/// objectives (pymoo's scaling; the order is Deb's). An objective on which all points are equal adds nothing.
pub fn crowding_distances(front: &[Vec<f64>]) -> Vec<f64> {
    let n = front.len();
    let Some(m) = front.first().map(Vec::len) else {
        return Vec::new();
    };
    let mut distance = vec![0.0; n];
    for k in 0..m {
        let values: Vec<f64> = front.iter().map(|p| p[k]).collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        distance[order[0]] = f64::INFINITY;
        distance[order[n - 1]] = f64::INFINITY;
        let range = values[order[n - 1]] - values[order[0]];
        if range <= 0.0 {
            continue;
        }
        for w in order.windows(3) {
            distance[w[1]] += (values[w[2]] - values[w[0]]) / range;
        }
    }
    distance.iter().map(|d| d / m as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominance_of_pairs() {
        assert_eq!(pareto_compare(&[1.0, 2.0], &[2.0, 3.0]), Ordering::Less);
        assert_eq!(pareto_compare(&[1.0, 3.0], &[1.0, 2.0]), Ordering::Greater);
        assert_eq!(pareto_compare(&[1.0, 3.0], &[2.0, 2.0]), Ordering::Equal);
        assert_eq!(pareto_compare(&[1.0, 2.0], &[1.0, 2.0]), Ordering::Equal);
    }

    /// Worked by hand: points on three fronts, a duplicate, and a point dominated by exactly one other.
    #[test]
    fn fronts_of_a_hand_worked_set() {
        let points = vec![
            vec![1.0, 5.0], // 0: front 0
            vec![2.0, 3.0], // 1: front 0
            vec![4.0, 1.0], // 2: front 0
            vec![3.0, 4.0], // 3: dominated by 1 -> front 1
            vec![5.0, 2.0], // 4: dominated by 2 -> front 1
            vec![2.0, 3.0], // 5: duplicate of 1 -> front 0
            vec![5.0, 5.0], // 6: dominated by 0, 3, 4 and 7 -> front 3
            vec![4.5, 4.5], // 7: dominated by 1, 2 and 3 (not by 0 or 4) -> front 2
        ];
        let fronts = non_dominated_fronts(&points);
        assert_eq!(fronts, vec![vec![0, 1, 2, 5], vec![3, 4], vec![7], vec![6]]);
    }

    /// Worked by hand on two four-point fronts of two objectives (the extremes are infinite).
    #[test]
    fn crowding_of_a_hand_worked_front() {
        let front = vec![
            vec![0.0, 4.0],
            vec![1.0, 3.0],
            vec![3.0, 1.0],
            vec![4.0, 0.0],
        ];
        let d = crowding_distances(&front);
        assert_eq!(d[0], f64::INFINITY);
        assert_eq!(d[3], f64::INFINITY);
        // point 1: objective 1 neighbours 0 and 3 -> 3/4; objective 2 neighbours 1 and 4 -> 3/4; mean 0.75.
        assert!((d[1] - 0.75).abs() < 1e-15, "{d:?}");
        // point 2: objective 1 neighbours 1 and 4 -> 3/4; objective 2 neighbours 0 and 3 -> 3/4.
        assert!((d[2] - 0.75).abs() < 1e-15, "{d:?}");
        let uneven = crowding_distances(&[
            vec![0.0, 10.0],
            vec![1.0, 9.0],
            vec![2.0, 2.0],
            vec![10.0, 0.0],
        ]);
        // point 1: (2 - 0) / 10 and (10 - 2) / 10 -> (0.2 + 0.8) / 2 = 0.5; point 2: (10 - 1) / 10 and
        // (9 - 0) / 10 -> 0.9.
        assert!(
            (uneven[1] - 0.5).abs() < 1e-15 && (uneven[2] - 0.9).abs() < 1e-15,
            "{uneven:?}"
        );
        assert_eq!(
            crowding_distances(&[vec![1.0, 1.0], vec![2.0, 0.0]]),
            vec![f64::INFINITY; 2]
        );
    }
}

//! Step 3: order. A stable topological sort: among the nodes whose dependencies are done, the
//! one declared first runs first, so a graph that is already in a valid order keeps it.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Orders the nodes `0..n` for which `keep` holds, honouring `edges` (before, after) between
/// kept nodes. On a cycle, returns the nodes left on it (in index order).
pub fn topological(
    n: usize,
    edges: &[(usize, usize)],
    keep: impl Fn(usize) -> bool,
) -> Result<Vec<usize>, Vec<usize>> {
    let mut indegree = vec![0usize; n];
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in edges {
        if keep(a) && keep(b) {
            indegree[b] += 1;
            out[a].push(b);
        }
    }
    let mut ready: BinaryHeap<Reverse<usize>> =
        (0..n).filter(|&i| keep(i) && indegree[i] == 0).map(Reverse).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(Reverse(i)) = ready.pop() {
        order.push(i);
        for &j in &out[i] {
            indegree[j] -= 1;
            if indegree[j] == 0 {
                ready.push(Reverse(j));
            }
        }
    }
    let kept = (0..n).filter(|&i| keep(i)).count();
    if order.len() == kept {
        Ok(order)
    } else {
        Err((0..n).filter(|&i| keep(i) && indegree[i] > 0).collect())
    }
}

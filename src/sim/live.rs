//! The live communication graph at a sampled instant: the graph's edges whose links are up,
//! between drones that have not failed; its components and algebraic connectivity.

use crate::graph::{lambda2, Csr};

/// Components and lambda_2 of the live graph; `down` flags the CSR entries whose link is
/// down (empty: none), `healthy[i]` whether drone i still flies in the formation.
/// `with_lambda2` asks for lambda_2 (0 without the eigen-solve when disconnected).
pub fn live_graph(
    g: &Csr,
    down: &[bool],
    healthy: &[bool],
    with_lambda2: bool,
) -> (usize, Option<f64>) {
    let mut index = vec![u32::MAX; healthy.len()];
    let mut m = 0usize;
    for (i, &h) in healthy.iter().enumerate() {
        if h {
            index[i] = m as u32;
            m += 1;
        }
    }
    let mut edges = Vec::new();
    for i in 0..g.nodes() {
        if index[i] == u32::MAX {
            continue;
        }
        for e in g.row_ptr[i] as usize..g.row_ptr[i + 1] as usize {
            let j = g.col[e] as usize;
            if j > i && index[j] != u32::MAX && !down.get(e).copied().unwrap_or(false) {
                edges.push((index[i] as usize, index[j] as usize, g.weight[e]));
            }
        }
    }
    if m == 0 {
        return (0, None);
    }
    let Ok(live) = Csr::from_edges(m, &edges) else {
        return (m, None);
    };
    let (_, comps) = live.components();
    let l2 = with_lambda2.then(|| if comps > 1 { 0.0 } else { lambda2(&live) });
    (comps, l2)
}

//! The live communication graph at a sampled instant: the graph's edges whose links are up,
//! between drones that have not failed; its components and algebraic connectivity.

use crate::graph::{lambda2_lobpcg_within, Csr, EXACT_MAX_NODES, LIVE_TOLERANCE};

/// `lambda_2` of a live graph, or the solve of it running on its own thread.
pub enum LiveLambda2 {
    /// Known now (0 for a disconnected graph).
    Now(f64),
    /// Being solved beside the flight (large graphs, to [`LIVE_TOLERANCE`]).
    Solving(std::thread::JoinHandle<f64>),
    /// The whole graph's, computed at the start on its own thread (every drone flying,
    /// every link up).
    Start,
}

impl LiveLambda2 {
    /// The value, waiting for its thread; `start` is the whole graph's.
    pub fn wait(self, start: Option<f64>) -> Option<f64> {
        match self {
            LiveLambda2::Now(v) => Some(v),
            LiveLambda2::Solving(h) => Some(h.join().unwrap_or(f64::NAN)),
            LiveLambda2::Start => start,
        }
    }
}

/// Components and lambda_2 of the live graph; `down` flags the CSR entries whose link is
/// down (empty: none), `healthy[i]` whether drone i still flies in the formation.
/// `with_lambda2` asks for lambda_2 (0 without the eigen-solve when disconnected); above
/// [`EXACT_MAX_NODES`] drones it is solved on a thread of its own, so the flight goes on.
pub fn live_graph(
    g: &Csr,
    down: &[bool],
    healthy: &[bool],
    with_lambda2: bool,
) -> (usize, Option<LiveLambda2>) {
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
    let l2 = with_lambda2.then(|| match (comps, live.nodes()) {
        (c, _) if c > 1 => LiveLambda2::Now(0.0),
        (_, n) if n > EXACT_MAX_NODES => LiveLambda2::Solving(std::thread::spawn(move || {
            lambda2_lobpcg_within(&live, LIVE_TOLERANCE).value
        })),
        _ => LiveLambda2::Now(crate::graph::lambda2(&live)),
    });
    (comps, l2)
}

//! Non-convex closed triangle meshes for the mesh fixture's tests, counter-clockwise seen from outside:
//! extruded polygons (an L-prism, a U-channel), a torus-like ring and a noisy subdivided sphere of a few
//! thousand faces.

use nalgebra::Vector3;

use super::rng::noise;

pub type Mesh = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

/// The L of the issue in the (x, z) plane: [0, .1] x [0, .03] and [0, .03] x [0, .1]; concave edge at
/// x = z = .03.
pub const L_POLYGON: [(f64, f64); 6] = [
    (0.0, 0.0),
    (0.1, 0.0),
    (0.1, 0.03),
    (0.03, 0.03),
    (0.03, 0.1),
    (0.0, 0.1),
];

/// A U in the (x, z) plane: [0, .1] x [0, .1] without the slot [.03, .07] x [.03, .1]; concave edges at
/// (.03, .03) and (.07, .03).
pub const U_POLYGON: [(f64, f64); 8] = [
    (0.0, 0.0),
    (0.1, 0.0),
    (0.1, 0.1),
    (0.07, 0.1),
    (0.07, 0.03),
    (0.03, 0.03),
    (0.03, 0.1),
    (0.0, 0.1),
];

fn cross2(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

/// Ear-clipping triangulation of a simple polygon given counter-clockwise in (x, z).
fn triangulate(poly: &[(f64, f64)]) -> Vec<[u32; 3]> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    while idx.len() > 3 {
        let n = idx.len();
        let ear = (0..n)
            .find(|&k| {
                let (a, b, c) = (idx[(k + n - 1) % n], idx[k], idx[(k + 1) % n]);
                cross2(poly[a], poly[b], poly[c]) > 0.0
                    && idx.iter().all(|&o| {
                        o == a
                            || o == b
                            || o == c
                            || !(cross2(poly[a], poly[b], poly[o]) >= 0.0
                                && cross2(poly[b], poly[c], poly[o]) >= 0.0
                                && cross2(poly[c], poly[a], poly[o]) >= 0.0)
                    })
            })
            .expect("simple counter-clockwise polygon");
        let (a, b, c) = (idx[(ear + n - 1) % n], idx[ear], idx[(ear + 1) % n]);
        out.push([a as u32, b as u32, c as u32]);
        idx.remove(ear);
    }
    out.push([idx[0] as u32, idx[1] as u32, idx[2] as u32]);
    out
}

/// The prism of a counter-clockwise (x, z) polygon over y in [-half_width, half_width].
pub fn extrude(poly: &[(f64, f64)], half_width: f64) -> Mesh {
    let n = poly.len() as u32;
    let mut v = Vec::new();
    for w in [-1.0, 1.0] {
        for &(x, z) in poly {
            v.push(Vector3::new(x, -w * half_width, z));
        }
    }
    let mut t = Vec::new();
    for [a, b, c] in triangulate(poly) {
        t.push([n + a, n + b, n + c]);
        t.push([a, c, b]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        t.push([i, j, n + j]);
        t.push([i, n + j, n + i]);
    }
    (v, t)
}

/// A torus of major radius `big` and tube radius `small` around the z axis through `centre`, `m` x `k`
/// quads.
pub fn torus(centre: Vector3<f64>, big: f64, small: f64, m: u32, k: u32) -> Mesh {
    let mut v = Vec::new();
    for i in 0..m {
        let u = 2.0 * std::f64::consts::PI * f64::from(i) / f64::from(m);
        for j in 0..k {
            let w = 2.0 * std::f64::consts::PI * f64::from(j) / f64::from(k);
            let r = big + small * w.cos();
            v.push(centre + Vector3::new(r * u.cos(), r * u.sin(), small * w.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % m) * k + (j % k);
    let mut t = Vec::new();
    for i in 0..m {
        for j in 0..k {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    (v, t)
}

/// An icosahedron subdivided `levels` times (20 * 4^levels faces) projected on the sphere of `radius`
/// around `centre`, each vertex's radius then scaled by 1 + `bump` * noise (non-convex bumps and dents).
pub fn noisy_sphere(centre: Vector3<f64>, radius: f64, levels: u32, bump: f64) -> Mesh {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3<f64>> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vector3::new(x, y, z).normalize())
    .collect();
    let mut t: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(4 * t.len());
        for [a, b, c] in t {
            let mut m = |i: u32, j: u32| {
                *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    v.push(((v[i as usize] + v[j as usize]) / 2.0).normalize());
                    (v.len() - 1) as u32
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        t = next;
    }
    let v = v
        .iter()
        .enumerate()
        .map(|(i, d)| centre + d * radius * (1.0 + bump * noise(i as u64)))
        .collect();
    (v, t)
}

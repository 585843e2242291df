//! The map against scenes whose truth is known: spheres seen by synthetic pinhole cameras.

use super::*;

/// A camera at `origin` looking at `target` (image up along +z), 80 x 60 pixels, 1.0 rad wide.
fn camera(origin: Vector3<f64>, target: Vector3<f64>) -> Pinhole {
    let f = (target - origin).normalize();
    let right = f.cross(&Vector3::z()).normalize();
    let down = f.cross(&right);
    Pinhole::from_axes(origin, right, down, 40.0 / 0.5f64.tan(), 80, 60, 1.0).unwrap()
}

/// The frame of `cam` seeing `spheres` (centre, radius) and the body balls (flagged as body).
fn render(cam: &Pinhole, spheres: &[(Vector3<f64>, f64)], body: &[BodyBall]) -> DepthFrame {
    let hit = |o: &Vector3<f64>, d: &Vector3<f64>, c: &Vector3<f64>, r: f64| {
        let oc = o - c;
        let b = d.dot(&oc);
        let disc = b * b - (oc.norm_squared() - r * r);
        (disc >= 0.0 && -b - disc.sqrt() > 0.0).then(|| -b - disc.sqrt())
    };
    let pixels = (0..cam.width * cam.height)
        .map(|k| {
            let d = cam.ray(k);
            let s = spheres.iter().filter_map(|(c, r)| hit(&cam.origin, &d, c, *r)).fold(f64::INFINITY, f64::min);
            let b = body.iter().filter_map(|bb| hit(&cam.origin, &d, &bb.center, bb.radius)).fold(f64::INFINITY, f64::min);
            if b < s && b < cam.max_range {
                Pixel::Body(b)
            } else if s < cam.max_range {
                Pixel::Surface(s)
            } else {
                Pixel::Nothing
            }
        })
        .collect();
    DepthFrame::new(cam.clone(), pixels).unwrap()
}

fn body_line(from: Vector3<f64>, to: Vector3<f64>, radius: f64) -> Vec<BodyBall> {
    (0..=20).map(|i| BodyBall { center: from + (to - from) * (i as f64 / 20.0), radius }).collect()
}

fn config() -> MapConfig {
    MapConfig { enabled: true, voxel: 0.002, range: 0.08, range_noise: 0.0, ..Default::default() }
}

#[test]
fn the_far_side_of_a_sphere_is_unknown_and_no_farther_than_the_truth() {
    // Camera at +x looking at a sphere; the body passes behind the sphere (-x side).
    let c = Vector3::new(0.0, 0.0, 0.15);
    let r = 0.02;
    let cam = camera(Vector3::new(0.3, 0.0, 0.15), c);
    let body = body_line(Vector3::new(-0.04, -0.05, 0.10), Vector3::new(-0.04, 0.05, 0.20), 0.006);
    let mut map = VoxelMap::new(config()).unwrap();
    let stats = map.integrate(&[render(&cam, &[(c, r)], &body)], &body, 0.0).unwrap();
    // Every surface pixel writes its shadow's cap, the silhouette's pixels their walls too.
    assert!(stats.hits > 50 && stats.unknown_written > stats.hits, "{stats:?}");
    let cloud = map.cloud();
    assert!(cloud.len() > 300);
    // Points just outside the sphere's far side (facing away from the camera): the map's
    // distance is at most the true one plus the cloud's error and one pixel's footprint (the
    // shadow's side walls run along the last rays that hit; the silhouette may lie up to a pixel
    // beyond them).
    let footprint = 0.3 / cam.focal;
    let mut checked = 0;
    for k in 0..200 {
        let a = k as f64 * 0.7;
        let n = Vector3::new(-1.0, 0.6 * a.cos(), 0.6 * a.sin()).normalize();
        let q = c + n * (r + 0.004 + 0.0001 * (k % 40) as f64);
        let truth = (q - c).norm() - r;
        let (d, _) = cloud.nearest(&q);
        assert!(d <= truth + cloud.distance_error() + footprint, "far side point {q:?}: map {d} > truth {truth}");
        checked += 1;
    }
    assert_eq!(checked, 200);
    // The unknown region is bounded: a point 3 sphere diameters behind is far from the cloud.
    let q = c - Vector3::x() * (r + 0.1);
    assert!(cloud.nearest(&q).0 > 0.015, "{}", cloud.nearest(&q).0);
    // Where the camera looked past the sphere nothing is stored.
    assert!(map.kind_at(&Vector3::new(0.0, 0.05, 0.15)).is_none());
    let front = [c + Vector3::x() * (r - 0.001), c + Vector3::x() * (r + 0.001)];
    assert!(front.iter().any(|p| map.kind_at(p) == Some(CellKind::Occupied)));
}

#[test]
fn a_second_camera_carves_the_first_ones_shadow() {
    let c = Vector3::new(0.0, 0.0, 0.15);
    let r = 0.02;
    let a = camera(Vector3::new(0.3, 0.0, 0.15), c);
    let b = camera(Vector3::new(0.0, 0.3, 0.15), c);
    let body = body_line(Vector3::new(-0.06, -0.06, 0.05), Vector3::new(-0.06, -0.06, 0.25), 0.006);
    // A camera stated noisier than this rendering (3 mm): its shadow's bound lies deeper.
    let noisy = MapConfig { range_noise: 0.003, ..config() };
    let mut one = VoxelMap::new(noisy.clone()).unwrap();
    one.integrate(&[render(&a, &[(c, r)], &body)], &body, 0.0).unwrap();
    let mut two = VoxelMap::new(noisy).unwrap();
    two.integrate(&[render(&a, &[(c, r)], &body), render(&b, &[(c, r)], &body)], &body, 0.0).unwrap();
    // Camera a's shadow reaches past the sphere's far side (its bound is conservative by two
    // pixel footprints and six noise deviations at the middle); camera b sees most of the part
    // on b's side (+y) free.
    let outside = |m: &VoxelMap| m.cells().filter(|(p, k)| *k == CellKind::Unknown && (p - c).norm() > r + 0.004 && p.x < c.x && p.y > c.y).count();
    let (o1, o2) = (outside(&one), outside(&two));
    assert!(o1 > 50 && 2 * o2 < o1, "{o1} {o2}");
    // Still no farther than the truth anywhere on the sphere's far side.
    for k in 0..100 {
        let t = k as f64 * 0.9;
        let n = Vector3::new(-1.0, -0.5 + 0.3 * t.cos(), 0.5 * t.sin()).normalize();
        let q = c + n * (r + 0.005);
        assert!(two.cloud().nearest(&q).0 <= (q - c).norm() - r + two.cloud().distance_error() + 0.3 / a.focal);
    }
}

#[test]
fn a_sphere_that_moves_away_is_carved_and_a_hidden_one_persists_then_decays() {
    let cam = camera(Vector3::new(0.3, 0.0, 0.15), Vector3::new(0.0, 0.0, 0.15));
    let body = body_line(Vector3::new(-0.1, -0.1, 0.0), Vector3::new(-0.1, -0.1, 0.3), 0.006);
    let cfg = MapConfig { range: 0.3, persistence: 1.0, ..config() };
    let mut map = VoxelMap::new(cfg).unwrap();
    let s0 = (Vector3::new(0.0, 0.0, 0.15), 0.015);
    map.integrate(&[render(&cam, &[s0], &body)], &body, 0.0).unwrap();
    let front = s0.0 + Vector3::x() * s0.1;
    assert_eq!(map.kind_at(&front), Some(CellKind::Occupied));
    // Gone: a few frames seeing past it carve it.
    for i in 1..=4 {
        map.integrate(&[render(&cam, &[], &body)], &body, 0.01 * i as f64).unwrap();
    }
    assert_eq!(map.kind_at(&front), None);
    assert_eq!(map.counts(), (0, 0));
    // Seen, then hidden (no reading where it is): kept, until the persistence runs out.
    map.integrate(&[render(&cam, &[s0], &body)], &body, 1.0).unwrap();
    let n = map.counts();
    assert!(n.0 > 20 && n.1 > 100, "{n:?}");
    let mut hidden = render(&cam, &[s0], &body);
    hidden.pixels.iter_mut().for_each(|p| *p = Pixel::Missing);
    map.integrate(std::slice::from_ref(&hidden), &body, 1.5).unwrap();
    assert_eq!(map.counts(), n);
    let stats = map.integrate(std::slice::from_ref(&hidden), &body, 2.01).unwrap();
    assert_eq!(map.counts(), (0, 0));
    assert_eq!(stats.decayed, n.0 + n.1);
}

#[test]
fn the_body_is_free_and_what_it_hides_is_kept() {
    let c = Vector3::new(-0.03, 0.0, 0.15);
    let cam = camera(Vector3::new(0.3, 0.0, 0.15), c);
    let mut map = VoxelMap::new(MapConfig { range: 0.3, ..config() }).unwrap();
    let away = body_line(Vector3::new(0.0, 0.1, 0.0), Vector3::new(0.0, 0.1, 0.3), 0.012);
    map.integrate(&[render(&cam, &[(c, 0.015)], &away)], &away, 0.0).unwrap();
    let before = map.counts();
    // The body now stands between the camera and the sphere: the sphere's cells stay.
    let between = body_line(Vector3::new(0.02, 0.0, 0.0), Vector3::new(0.02, 0.0, 0.3), 0.012);
    let stats = map.integrate(&[render(&cam, &[(c, 0.015)], &between)], &between, 0.01).unwrap();
    assert_eq!(stats.hits, 0);
    assert_eq!(map.counts().0, before.0);
    // A body moving through stored cells frees them.
    let through = body_line(Vector3::new(-0.03, 0.0, 0.0), Vector3::new(-0.03, 0.0, 0.3), 0.012);
    let mut hidden = render(&cam, &[], &through);
    hidden.pixels.iter_mut().for_each(|p| *p = Pixel::Missing);
    let stats = map.integrate(&[hidden], &through, 0.02).unwrap();
    assert!(stats.body_freed > 50, "{stats:?}");
    assert!(map.cells().all(|(p, _)| through.iter().all(|b| (p - b.center).norm() >= b.radius)));
}

#[test]
fn a_moving_sphere_gets_its_velocity_and_a_new_one_the_speed_bound() {
    let cam = camera(Vector3::new(0.3, 0.0, 0.15), Vector3::new(0.0, 0.0, 0.15));
    let body = body_line(Vector3::new(-0.05, -0.05, 0.05), Vector3::new(-0.05, -0.05, 0.25), 0.006);
    let mut map = VoxelMap::new(MapConfig { range: 0.3, ..config() }).unwrap();
    let v = Vector3::new(0.0, 0.03, 0.0);
    let dt = 0.01;
    for i in 0..60 {
        let t = i as f64 * dt;
        let s = (Vector3::new(0.0, -0.03, 0.15) + v * t, 0.02);
        map.integrate(&[render(&cam, &[s], &body)], &body, t).unwrap();
        let m = map.cloud().motion();
        assert!(!m.is_empty());
        if i == 0 {
            assert!(m.iter().all(|m| m.uncertainty == f64::from(0.05f32) && m.velocity == Vector3::zeros()));
        }
    }
    // Cells hit in the last frame carry an estimate near the true velocity.
    let m = map.cloud().motion();
    let best = m.iter().map(|m| (m.velocity - v).norm()).fold(f64::INFINITY, f64::min);
    assert!(best < 0.008, "velocity error {best}");
    assert!(m.iter().any(|m| m.uncertainty < 0.05));
}

#[test]
fn bad_settings_name_their_key() {
    for (cfg, key) in [
        (MapConfig { voxel: 0.0, ..Default::default() }, "voxel"),
        (MapConfig { unknown_depth: f64::NAN, ..Default::default() }, "unknown_depth"),
        (MapConfig { settle: 0, ..Default::default() }, "settle"),
        (MapConfig { range_noise: -1.0, ..Default::default() }, "range_noise"),
    ] {
        let e = VoxelMap::new(cfg).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{key}: expected")), "{e}");
    }
    let mut map = VoxelMap::new(MapConfig::default()).unwrap();
    assert!(map.integrate(&[], &[], f64::NAN).unwrap_err().to_string().starts_with("t: expected"));
}

#[test]
fn every_hasher_gives_the_same_map() {
    let cam = camera(Vector3::new(0.3, 0.05, 0.18), Vector3::new(0.0, 0.0, 0.15));
    let body = body_line(Vector3::new(-0.05, -0.05, 0.05), Vector3::new(-0.05, -0.05, 0.25), 0.006);
    let f = render(&cam, &[(Vector3::new(0.0, 0.0, 0.15), 0.02), (Vector3::new(-0.02, 0.04, 0.2), 0.03)], &body);
    let mut a = VoxelMap::new(config()).unwrap();
    let mut b = VoxelMap::<KeyHash>::with_hasher(config()).unwrap();
    let mut c = VoxelMap::<std::hash::RandomState>::with_hasher(config()).unwrap();
    let sa = a.integrate(std::slice::from_ref(&f), &body, 0.0).unwrap();
    assert_eq!(sa, b.integrate(std::slice::from_ref(&f), &body, 0.0).unwrap());
    assert_eq!(sa, c.integrate(std::slice::from_ref(&f), &body, 0.0).unwrap());
    let sorted = |m: &dyn Fn() -> Vec<[i64; 3]>| {
        let mut v = m();
        v.sort();
        v
    };
    let keys = |cells: Vec<Vector3<f64>>| {
        cells.iter().map(|p| [(p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64, (p.z * 1e6).round() as i64]).collect::<Vec<_>>()
    };
    let ka = sorted(&|| keys(a.cells().map(|c| c.0).collect()));
    let kb = sorted(&|| keys(b.cells().map(|c| c.0).collect()));
    let kc = sorted(&|| keys(c.cells().map(|c| c.0).collect()));
    assert_eq!(ka, kb);
    assert_eq!(ka, kc);
}

#[test]
fn a_static_sphere_the_body_sweeps_across_is_static_once_its_cells_have_stood() {
    // The body moves across the front of a static sphere at 0.1 m/s: the visible part (and its
    // centroid) slides, the surface does not. After the static window most cloud points of the
    // sphere (0.72 at least, measured) have velocity zero and an uncertainty of half a voxel over
    // the window; the rest are cells the body uncovered less than a window ago and shadow cells
    // written in the first window and hidden by the body since, which keep the speed bound. (The
    // centroid's estimate gave every point at least 5 mm/s of uncertainty: a share of 0.)
    let c = Vector3::new(0.0, 0.0, 0.15);
    let cam = camera(Vector3::new(0.3, 0.0, 0.15), c);
    let mut map = VoxelMap::new(MapConfig { range: 0.3, ..config() }).unwrap();
    let dt = 0.01;
    let still = 0.5 * config().voxel / STATIC_WINDOW;
    let mut shares = Vec::new();
    for i in 0..60 {
        let t = i as f64 * dt;
        let y = -0.04 + 0.1 * t;
        let body = body_line(Vector3::new(0.04, y, 0.0), Vector3::new(0.04, y, 0.3), 0.008);
        map.integrate(&[render(&cam, &[(c, 0.02)], &body)], &body, t).unwrap();
        let m = map.cloud().motion();
        assert!(!m.is_empty());
        assert!(m.iter().all(|m| m.velocity.norm() + m.uncertainty <= 0.05 + 1e-6));
        if t >= STATIC_WINDOW + 2.0 * dt {
            shares.push(m.iter().filter(|m| m.velocity.norm() + m.uncertainty <= still + 1e-6).count() as f64 / m.len() as f64);
        }
    }
    let least = shares.iter().copied().fold(1.0, f64::min);
    assert!(least >= 0.6, "least share of static points {least}");
}

#[test]
fn a_sphere_moving_slowly_in_is_not_static() {
    // 20 mm/s toward the camera: its hits keep landing in cells it did not occupy a window ago.
    let cam = camera(Vector3::new(0.3, 0.0, 0.15), Vector3::new(0.0, 0.0, 0.15));
    let body = body_line(Vector3::new(-0.05, -0.05, 0.05), Vector3::new(-0.05, -0.05, 0.25), 0.006);
    let mut map = VoxelMap::new(MapConfig { range: 0.3, ..config() }).unwrap();
    let v = Vector3::new(0.02, 0.0, 0.0);
    for i in 0..80 {
        let t = i as f64 * 0.01;
        map.integrate(&[render(&cam, &[(Vector3::new(0.0, 0.0, 0.15) + v * t, 0.02)], &body)], &body, t).unwrap();
    }
    let m = map.cloud().motion();
    let closing = m.iter().map(|m| m.velocity.dot(&v.normalize()) + m.uncertainty).fold(0.0, f64::max);
    assert!(closing >= 0.015, "closing speed bound {closing} m/s");
}

#[test]
fn a_cell_is_32_bytes() {
    // The distance bound lives in what was padding: memory per stored cell is unchanged.
    assert_eq!(std::mem::size_of::<Cell>(), 32);
    assert_eq!(VoxelMap::<rustc_hash::FxBuildHasher>::CELL_BYTES, 41);
}

#[test]
fn the_cloud_is_every_stored_cell_within_range_of_the_body_as_it_moves() {
    // The body sweeps past two spheres, slowly in some frames (the cells' stored distance bounds
    // decide), by centimetres in others, and once with fewer balls; the map stores more than it
    // exports. Every frame, the cloud holds exactly the stored cells whose distance to the body,
    // over every ball, is within range (and nearer than range + the body's bounding radius to
    // its centre, what the map considers at all), and no stored cell lies inside the body.
    let cam = camera(Vector3::new(0.3, 0.05, 0.18), Vector3::new(0.0, 0.0, 0.15));
    let spheres = [(Vector3::new(0.0, 0.0, 0.15), 0.02), (Vector3::new(-0.02, 0.045, 0.2), 0.025)];
    let cfg = MapConfig { range: 0.03, ..config() };
    let mut map = VoxelMap::new(cfg.clone()).unwrap();
    let (mut exported, mut left_out) = (0, 0);
    for f in 0..60 {
        let x = -0.06 + 0.0005 * f as f64 + if f % 20 == 10 { 0.02 } else { 0.0 };
        let mut body = body_line(Vector3::new(x, -0.04, 0.05), Vector3::new(x + 0.01, 0.05, 0.25), 0.008);
        if f == 30 {
            body.truncate(15);
        }
        map.integrate(&[render(&cam, &spheres, &body)], &body, 0.01 * f as f64).unwrap();
        let (bc, br) = bounding_ball(&body);
        let gap = |p: &Vector3<f64>| body.iter().map(|b| (p - b.center).norm() - b.radius).fold(f64::INFINITY, f64::min);
        let key = |p: &Vector3<f64>| [(p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64, (p.z * 1e6).round() as i64];
        let mut want: Vec<[i64; 3]> =
            map.cells().map(|(p, _)| p).filter(|p| (p - bc).norm() <= br + cfg.range && gap(p) <= cfg.range).map(|p| key(&p)).collect();
        let mut got: Vec<[i64; 3]> = map.cloud().points().iter().map(key).collect();
        want.sort();
        got.sort();
        assert_eq!(got, want, "frame {f}");
        assert!(map.cells().all(|(p, _)| (p - bc).norm() > br + cfg.range || gap(&p) >= 0.0), "frame {f}");
        exported += got.len();
        left_out += map.cells().count() - got.len();
    }
    assert!(exported > 10_000 && left_out > 10_000, "{exported} {left_out}");
}

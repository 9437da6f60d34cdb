//! The viridis colour map (perceptually uniform; van der Walt & Smith, matplotlib).

/// Viridis at 9 evenly spaced stops (sRGB, 0..255), linearly interpolated between.
const VIRIDIS: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// The colour of `t` in `[0, 1]` (clamped; NaN is grey).
pub fn viridis(t: f64) -> [u8; 3] {
    if t.is_nan() {
        return [128, 128, 128];
    }
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let c = |k: usize| (VIRIDIS[i][k] * (1.0 - f) + VIRIDIS[i + 1][k] * f).round() as u8;
    [c(0), c(1), c(2)]
}

/// A diverging map for signed values: blue at `t = -1`, near-white at 0, red at `+1`
/// (the end and middle colours of Moreland's cool-warm map), linear in between;
/// clamped; NaN is grey.
pub fn diverging(t: f64) -> [u8; 3] {
    const COOL: [f64; 3] = [59.0, 76.0, 192.0];
    const MID: [f64; 3] = [221.0, 221.0, 221.0];
    const WARM: [f64; 3] = [180.0, 4.0, 38.0];
    if t.is_nan() {
        return [128, 128, 128];
    }
    let t = t.clamp(-1.0, 1.0);
    let (a, b, f) = if t < 0.0 { (MID, COOL, -t) } else { (MID, WARM, t) };
    let c = |k: usize| (a[k] * (1.0 - f) + b[k] * f).round() as u8;
    [c(0), c(1), c(2)]
}

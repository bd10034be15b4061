// The pcgc helper library for OpenSCAD: Blender's node semantics, written as OpenSCAD functions
// and modules. The openscad target copies in only the blocks a program uses; each block starts
// with a `//@ name: dependencies` line. Angles are radians in PCG and degrees in OpenSCAD.

//@ pcg_div:
// Blender's safe division: 0 when dividing by 0.
function pcg_div(a, b) = b == 0 ? 0 : a / b;

//@ pcg_vdiv: pcg_div
function pcg_vdiv(a, b) = [for (i = [0 : 2]) pcg_div(a[i], b[i])];

//@ pcg_vmul:
function pcg_vmul(a, b) = [for (i = [0 : 2]) a[i] * b[i]];

//@ pcg_mod:
// Truncated modulo (C's fmod, the sign of a), 0 when b is 0.
function pcg_mod(a, b) = b == 0 ? 0 : a % b;

//@ pcg_vmod: pcg_mod
function pcg_vmod(a, b) = [for (i = [0 : 2]) pcg_mod(a[i], b[i])];

//@ pcg_vmin:
function pcg_vmin(a, b) = [for (i = [0 : 2]) min(a[i], b[i])];

//@ pcg_vmax:
function pcg_vmax(a, b) = [for (i = [0 : 2]) max(a[i], b[i])];

//@ pcg_pow:
// 0 for a negative base with a fractional exponent, as Blender's safe power.
function pcg_pow(a, b) = a < 0 && b != floor(b) ? 0 : pow(a, b);

//@ pcg_sqrt:
function pcg_sqrt(a) = a > 0 ? sqrt(a) : 0;

//@ pcg_log: pcg_div
function pcg_log(a, b) = a <= 0 || b <= 0 ? 0 : pcg_div(ln(a), ln(b));

//@ pcg_trunc:
function pcg_trunc(a) = a < 0 ? ceil(a) : floor(a);

//@ pcg_fract:
function pcg_fract(a) = a - floor(a);

//@ pcg_map_range: pcg_div
function pcg_map_range(v, a, b, c, d, clamped) =
    let(out = c + pcg_div(v - a, b - a) * (d - c))
    clamped ? min(max(out, min(c, d)), max(c, d)) : out;

//@ pcg_normalize:
function pcg_normalize(v) = norm(v) == 0 ? [0, 0, 0] : v / norm(v);

//@ pcg_f32: pcg_round_even
// A number rounded to float32, as Blender's sockets hold it: applied where OpenSCAD's doubles
// could land on the other side of a floor, ceil, round or comparison than Blender does.
function pcg_f32(x) =
    x == 0 || x != x || abs(x) == 1 / 0 ? x
    : let(e0 = floor(ln(abs(x)) / ln(2)),
          e = abs(x) >= pow(2, e0 + 1) ? e0 + 1 : abs(x) < pow(2, e0) ? e0 - 1 : e0,
          q = pow(2, max(e, -126) - 23))
      pcg_round_even(x / q) * q;

//@ pcg_round_even:
function pcg_round_even(y) = let(f = floor(y), d = y - f) d > 0.5 || (d == 0.5 && f % 2 != 0) ? f + 1 : f;

//@ pcg_f32v: pcg_f32
function pcg_f32v(v) = [for (c = v) pcg_f32(c)];

//@ pcg_arc:
// Blender's Arc (Radius mode) as a spline: n points from `start` over `sweep` degrees (the rest of
// the circle when inverted); with its centre, one more point and closed.
function pcg_arc(r, start, sweep, n, center, invert) =
    let(s = invert ? sweep - 360 : sweep,
        pts = [for (i = [0 : n - 1]) let(t = start + i * s / (n - 1)) [r * cos(t), r * sin(t), 0]])
    [center ? concat(pts, [[0, 0, 0]]) : pts, center];

//@ pcg_rotate:
// Blender's Euler XYZ rotation (X, then Y, then Z) of a point, in degrees, as rotate() does.
function pcg_rotate(r, p) =
    let(a = [p[0], p[1] * cos(r[0]) - p[2] * sin(r[0]), p[1] * sin(r[0]) + p[2] * cos(r[0])],
        b = [a[0] * cos(r[1]) + a[2] * sin(r[1]), a[1], a[2] * cos(r[1]) - a[0] * sin(r[1])])
    [b[0] * cos(r[2]) - b[1] * sin(r[2]), b[0] * sin(r[2]) + b[1] * cos(r[2]), b[2]];

//@ pcg_transform_points: pcg_rotate
// Scale, then rotate, then translate, as Blender's Transform node.
function pcg_transform_points(pts, t, r, s) = [for (p = pts) t + pcg_rotate(r, [p[0] * s[0], p[1] * s[1], p[2] * s[2]])];

//@ pcg_transform_curve: pcg_transform_points
// A curve is a list of splines; a spline is [points, cyclic].
function pcg_transform_curve(c, t, r, s) = [for (sp = c) [pcg_transform_points(sp[0], t, r, s), sp[1]]];

//@ pcg_reverse_curve:
function pcg_reverse_curve(c) = [for (sp = c) [[for (i = [len(sp[0]) - 1 : -1 : 0]) sp[0][i]], sp[1]]];

//@ pcg_points:
function pcg_points(c) = [for (sp = c) each sp[0]];

//@ pcg_ring:
// n points on a circle in the XY plane, the first on +X, counter-clockwise (Blender's order).
function pcg_ring(r, n) = [for (i = [0 : 1 : n - 1]) [r * cos(360 * i / n), r * sin(360 * i / n), 0]];

//@ pcg_rectangle:
function pcg_rectangle(w, h) = [[[w / 2, h / 2, 0], [-w / 2, h / 2, 0], [-w / 2, -h / 2, 0], [w / 2, -h / 2, 0]], true];

//@ pcg_grid_points:
function pcg_grid_points(sx, sy, nx, ny) =
    [for (i = [0 : 1 : nx - 1]) for (j = [0 : 1 : ny - 1]) [sx * (i / (nx - 1) - 0.5), sy * (j / (ny - 1) - 0.5), 0]];

//@ pcg_line_points:
function pcg_line_points(count, start, offset) = [for (i = [0 : 1 : count - 1]) start + i * offset];

//@ pcg_fillet_curve: pcg_fillet_corner
// Blender's poly fillet: each inner corner becomes count + 1 points on an arc of radius r.
function pcg_fillet_curve(c, r, count, limit) = [for (sp = c)
    len(sp[0]) < 3 ? sp
    : [[for (i = [0 : len(sp[0]) - 1]) each pcg_fillet_corner(sp[0], i, sp[1], r, count, limit)], sp[1]]];

//@ pcg_fillet_corner:
function pcg_fillet_corner(p, i, cyclic, r, count, limit) =
    let(n = len(p))
    !cyclic && (i == 0 || i == n - 1) ? [p[i]]
    : let(a0 = p[(i + n - 1) % n] - p[i], b0 = p[(i + 1) % n] - p[i], la = norm(a0), lb = norm(b0))
      la <= 1e-12 || lb <= 1e-12 ? [for (k = [0 : count]) p[i]]
      : let(a = a0 / la, b = b0 / lb,
            turn = 180 - acos(max(-1, min(1, a * b))),
            d0 = r * tan(turn / 2),
            over = limit && d0 > min(la, lb) / 2,
            rr = over && d0 > 0 ? r * (min(la, lb) / 2) / d0 : r,
            d = over ? min(la, lb) / 2 : d0)
        turn <= 1e-9 * 180 / PI || rr <= 0 ? [for (k = [0 : count]) p[i]]
        : let(bis = (a + b) / max(norm(a + b), 1e-30),
              centre = p[i] + bis * sqrt(rr * rr + d * d),
              axis = cross(b, a) / max(norm(cross(b, a)), 1e-30),
              v0 = p[i] + a * d - centre,
              kv = axis * v0)
          [for (k = [0 : count]) let(ang = turn * k / count)
              centre + v0 * cos(ang) + cross(axis, v0) * sin(ang) + axis * kv * (1 - cos(ang))];

//@ pcg_signed_area:
function pcg_signed_area(pts) = let(n = len(pts))
    pcg_sum([for (i = [0 : n - 1]) pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1]]) / 2;
function pcg_sum(v, i = 0) = i >= len(v) ? 0 : v[i] + pcg_sum(v, i + 1);

//@ pcg_xy:
function pcg_xy(pts) = [for (p = pts) [p[0], p[1]]];

//@ pcg_fill: pcg_signed_area
// Blender's Fill Curve: every face looks up (+Z), so a clockwise outline is taken the other way.
function pcg_fill(curve) = [for (sp = curve) pcg_signed_area(sp[0]) < 0 ? [[for (i = [len(sp[0]) - 1 : -1 : 0]) sp[0][i]], sp[1]] : sp];

//@ pcg_extrude: pcg_signed_area pcg_xy
// Blender's Extrude Mesh of flat faces in a plane z = const: each face moves along its normal
// (+Z when counter-clockwise) by h. A curve's splines are the faces (Fill Curve).
module pcg_extrude(faces, h) {
    for (f = faces) if (len(f[0]) >= 3) {
        up = (pcg_signed_area(f[0]) >= 0) == (h >= 0);
        translate([0, 0, f[0][0][2] - (up ? 0 : abs(h))]) linear_extrude(abs(h)) polygon(pcg_xy(f[0]));
    }
}

//@ pcg_frame:
// The frame Blender's Curve to Mesh puts at the start of a straight segment from a to b:
// columns normal, binormal, tangent (minimum twist, seeded from cross(tangent, Z)).
function pcg_frame(a, b) =
    let(t = (b - a) / max(norm(b - a), 1e-30),
        c = cross(t, [0, 0, 1]),
        cy = cross(t, [0, 1, 0]),
        n = norm(c) >= 1e-12 ? c / norm(c) : norm(cy) >= 1e-12 ? -cy / norm(cy) : [1, 0, 0],
        bn = cross(t, n))
    [[n[0], bn[0], t[0], a[0]], [n[1], bn[1], t[1], a[1]], [n[2], bn[2], t[2], a[2]], [0, 0, 0, 1]];

//@ pcg_sweep: pcg_frame pcg_xy
// Curve to Mesh with a closed profile: along a straight segment (with caps) a prism in the
// segment's frame; around a circle about Z, rotate_extrude (the profile's y points down there).
module pcg_sweep(path, profile) {
    for (sp = path) if (!sp[1] && len(sp[0]) == 2) {
        multmatrix(pcg_frame(sp[0][0], sp[0][1]))
            for (q = profile) if (len(q[0]) >= 3)
                translate([0, 0, q[0][0][2]]) linear_extrude(norm(sp[0][1] - sp[0][0])) polygon(pcg_xy(q[0]));
    } else if (sp[1]) {
        rotate(180) rotate_extrude($fn = len(sp[0]))  // a full turn starts at 180° in OpenSCAD: back to +X
            for (q = profile) if (len(q[0]) >= 3) polygon([for (p = q[0]) [norm(sp[0][0]) + p[0], -p[1]]]);
    }
}

//@ pcg_instance:
// Instance on Points: a copy on each point, rotated (degrees) and scaled.
module pcg_instance(points, rotation, scale) {
    for (p = points) translate(p) rotate(rotation) scale(scale) children();
}

//@ pcg_array:
// count copies, the i-th moved by i * offset (an explicit step keeps count = 0 empty).
module pcg_array(count, offset) {
    for (i = [0 : 1 : count - 1]) translate(i * offset) children();
}

//@ pcg_array_turned:
// pcg_array whose i-th copy also turns by i * rotation (degrees, X then Y then Z as Blender's
// Euler XYZ) about its own origin and is scaled by scale ^ i.
module pcg_array_turned(count, offset, rotation, scale) {
    for (i = [0 : 1 : count - 1])
        translate(i * offset) rotate(i * rotation) scale([for (s = scale) pow(s, i)]) children();
}

//@ pcg_mirror:
// The geometry together with its mirror image.
module pcg_mirror(axis) {
    children();
    mirror(axis) children();
}

//@ pcg_uv_sphere:
// Blender's UV sphere: a pole on +Z and -Z, rings - 1 rings of segments points, the first on +X.
// (A full-turn rotate_extrude starts at 180° in OpenSCAD, hence the turn back: odd counts differ.)
module pcg_uv_sphere(r, segments, rings) {
    rotate(180) rotate_extrude($fn = segments) polygon([for (k = [0 : rings]) [r * sin(180 * k / rings), r * cos(180 * k / rings)]]);
}

//@ pcg_torus:
// A circle of radius minor swept around one of radius major (Blender builds it so).
module pcg_torus(major, minor, major_segments, minor_segments) {
    rotate(180) rotate_extrude($fn = major_segments) translate([major, 0]) circle(r = minor, $fn = minor_segments);
}

//@ pcg_spiral: pcg_f32
// Blender's Spiral as a curve: resolution × rotations segments (in float32, truncated, at least
// one), clockwise seen from +Z unless reversed, radius and height in equal steps; no turn, no curve.
function pcg_spiral(res, rot, r0, r1, h, reverse) = rot <= 0 ? [] :
    let(n = max(floor(pcg_f32(res * pcg_f32(rot))), 1), s = reverse ? 1 : -1)
    [[[for (i = [0 : n]) let(t = s * 360 * rot * i / n, r = r0 + i * (r1 - r0) / n) [r * cos(t), r * sin(t), i * h / n]], false]];

//@ pcg_star:
// Blender's Star as a curve: an outer point every 360/n degrees from +X, each followed by an inner
// one half a step (plus the twist) further; closed.
function pcg_star(n, inner, outer, twist) = let(step = 360 / n)
    [[[for (i = [0 : n - 1]) each [[outer * cos(step * i), outer * sin(step * i), 0],
        let(t = step * i + step / 2 + twist) [inner * cos(t), inner * sin(t), 0]]], true]];

//@ pcg_quadratic_bezier:
// Blender's Quadratic Bézier as a curve: n + 1 points, each the mix of the mixes a→b and b→c.
function pcg_quadratic_bezier(n, a, b, c) =
    [[[for (i = [0 : n]) let(t = i / n, q1 = a + (b - a) * t, q2 = b + (c - b) * t) q1 + (q2 - q1) * t], false]];

//@ pcg_lengths: pcg_cumsum
// The accumulated length of a spline at the end of each segment (the closing one when cyclic).
function pcg_lengths(p, cyclic) = let(m = cyclic ? len(p) : len(p) - 1)
    pcg_cumsum([for (i = [0 : m - 1]) norm(p[(i + 1) % len(p)] - p[i])]);

//@ pcg_cumsum:
function pcg_cumsum(v, i = 0, out = []) = i >= len(v) ? out : pcg_cumsum(v, i + 1, concat(out, [(i == 0 ? 0 : out[i - 1]) + v[i]]));

//@ pcg_at_length: pcg_upper
// The point at length s along a spline of accumulated lengths L: on the first segment whose end is
// past s; at or past the whole length, the end of the last segment (Blender's sample_at_length).
function pcg_at_length(p, cyclic, L, s) = let(m = len(L))
    s >= L[m - 1] ? p[cyclic ? 0 : m] :
    let(k = pcg_upper(L, s), a = k == 0 ? 0 : L[k - 1], seg = L[k] - a, f = seg > 0 ? (s - a) / seg : 0)
    p[k] + (p[(k + 1) % len(p)] - p[k]) * f;

//@ pcg_upper:
function pcg_upper(L, s, k = 0) = k >= len(L) - 1 || L[k] > s ? k : pcg_upper(L, s, k + 1);

//@ pcg_resample_curve: pcg_lengths pcg_at_length
// Blender's Resample Curve (count mode): count points at equal lengths along each spline, an open
// one from end to end, a closed one around its loop (still closed).
function pcg_resample_curve(c, count) = [for (sp = c) let(p = sp[0], cyclic = sp[1])
    len(p) < 2 || count == 1 ? [[for (i = [0 : count - 1]) p[0]], cyclic] :
    let(L = pcg_lengths(p, cyclic), total = L[len(L) - 1], step = total / (count - (cyclic ? 0 : 1)))
    [[for (i = [0 : count - 1]) pcg_at_length(p, cyclic, L, min(total, i * step))], cyclic]];

//@ pcg_trim_curve: pcg_lengths pcg_at_length
// Blender's Trim Curve (factor mode): each spline between the lengths the factors give (clamped),
// opened; a closed one wraps round when the end comes before the start. An open spline whose end
// factor is not after its start is one point.
function pcg_trim_curve(c, start, end) = [for (sp = c) let(p = sp[0], cyclic = sp[1])
    len(p) < 2 ? [p, false] :
    let(L = pcg_lengths(p, cyclic), total = L[len(L) - 1],
        a = min(max(start * total, 0), total),
        b0 = !cyclic && end <= start ? a : min(max(end * total, 0), total),
        same = cyclic ? (a == total ? 0 : a) == (b0 == total ? 0 : b0) : a == b0)
    same && b0 <= a ? [[pcg_at_length(p, cyclic, L, a)], false] :
    let(b = b0 < a ? b0 + total : b0,
        marks = concat([0], cyclic ? [for (i = [0 : len(L) - 2]) L[i]] : L),
        inside = [for (turn = cyclic ? [0, 1] : [0]) for (i = [0 : len(p) - 1])
            let(t = marks[i] + turn * total) if (t > a && t < b) p[i]])
    [concat([pcg_at_length(p, cyclic, L, a)], inside, [pcg_at_length(p, cyclic, L, b > total ? b - total : b)]), false]];

//@ pcg_xor:
// uint32 exclusive or, a bit at a time: OpenSCAD 2021 has no bitwise operators, and its doubles
// hold every uint32 exactly.
function pcg_xor(a, b, bit = 1, acc = 0) = bit > 2147483648 ? acc
    : pcg_xor(a, b, bit * 2, acc + (floor(a / bit) % 2 != floor(b / bit) % 2 ? bit : 0));

//@ pcg_hash: pcg_xor
// Blender's noise::hash of one to three keys (Bob Jenkins' lookup3 final mix) in uint32
// arithmetic: a rotation and a wrapping subtraction written with exact multiples of powers of 2.
function pcg_hash(keys) = let(
    m = 4294967296,
    u = function(k) (k % m + m) % m,
    rot = function(x, k) (x % pow(2, 32 - k)) * pow(2, k) + floor(x / pow(2, 32 - k)),
    mix = function(x, y, z, k) (pcg_xor(x, y) - rot(z, k) + m) % m,
    init = (3735928559 + 13 + 4 * len(keys)) % m,
    a0 = (init + u(keys[0])) % m,
    b0 = len(keys) > 1 ? (init + u(keys[1])) % m : init,
    c0 = len(keys) > 2 ? (init + u(keys[2])) % m : init,
    c1 = mix(c0, b0, b0, 14), a1 = mix(a0, c1, c1, 11), b1 = mix(b0, a1, a1, 25),
    c2 = mix(c1, b1, b1, 16), a2 = mix(a1, c2, c2, 4), b2 = mix(b1, a2, a2, 14),
    c3 = mix(c2, b2, b2, 24))
    c3;

//@ pcg_hash_float: pcg_hash pcg_f32
// noise::hash_to_float: the hash as a float32 over 2^32 (exact: a power of two).
function pcg_hash_float(keys) = pcg_f32(pcg_hash(keys)) / 4294967296;

//@ pcg_random_float: pcg_hash_float pcg_f32
// Random Value, Float, bit for bit: every step in float32 as Blender computes it.
function pcg_random_float(lo, hi, id, seed) =
    let(l = pcg_f32(lo), h = pcg_f32(hi)) pcg_f32(pcg_f32(pcg_hash_float([seed, id]) * pcg_f32(h - l)) + l);

//@ pcg_random_vector: pcg_hash_float pcg_f32
// Random Value, Vector: component k hashes (seed, id, k).
function pcg_random_vector(lo, hi, id, seed) = [for (k = [0 : 2])
    let(l = pcg_f32(lo[k]), h = pcg_f32(hi[k])) pcg_f32(pcg_f32(pcg_hash_float([seed, id, k]) * pcg_f32(h - l)) + l)];

//@ pcg_random_bool: pcg_hash_float pcg_f32
// Random Value, Boolean: the hash of (id, seed) at most the probability.
function pcg_random_bool(p, id, seed) = pcg_hash_float([id, seed]) <= pcg_f32(p);

//@ pcg_euler:
// Blender's Euler XYZ (degrees) as a 3×3 matrix: Rz · Ry · Rx.
function pcg_euler(r) = let(cx = cos(r[0]), cy = cos(r[1]), cz = cos(r[2]), sx = sin(r[0]), sy = sin(r[1]), sz = sin(r[2]))
    [[cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz],
     [cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz],
     [-sy, sx * cy, cx * cy]];

//@ pcg_affine:
// A 4×4 matrix from a 3×3 linear part and a translation.
function pcg_affine(l, t) = [[l[0][0], l[0][1], l[0][2], t[0]], [l[1][0], l[1][1], l[1][2], t[1]],
    [l[2][0], l[2][1], l[2][2], t[2]], [0, 0, 0, 1]];

//@ pcg_trs: pcg_euler pcg_affine
// An instance's transform: translate, rotate (degrees), scale, as Instance on Points sets it.
function pcg_trs(t, r, s) = let(e = pcg_euler(r))
    pcg_affine([for (i = [0 : 2]) [for (j = [0 : 2]) e[i][j] * s[j]]], t);

//@ pcg_origin:
// Where an instance is: its transform's translation.
function pcg_origin(m) = [m[0][3], m[1][3], m[2][3]];

//@ pcg_about: pcg_affine
// T(c) · L · T(-c): a linear map about a point.
function pcg_about(c, l) = pcg_affine(l, c - l * c);

//@ pcg_axis_angle:
// Rodrigues' rotation matrix about a unit axis, the angle in degrees.
function pcg_axis_angle(k, angle) = let(x = k[0], y = k[1], z = k[2], c = cos(angle), s = sin(angle), t = 1 - c)
    [[c + x * x * t, x * y * t - z * s, x * z * t + y * s],
     [x * y * t + z * s, c + y * y * t, y * z * t - x * s],
     [x * z * t - y * s, y * z * t + x * s, c + z * z * t]];

//@ pcg_rotate_copy: pcg_euler pcg_about pcg_axis_angle pcg_origin
// Rotate Instances on one transform m (node_geo_instances_rotate.cc): in local space it turns about
// the instance's own normalized axes, X then Y then Z, about the pivot carried by the instance;
// else by the Euler rotation about the pivot. The turn goes on the world side either way.
function pcg_rotate_copy(m, r, pivot, local) =
    let(l = [for (i = [0 : 2]) [m[i][0], m[i][1], m[i][2]]],
        col = function(j) let(v = [l[0][j], l[1][j], l[2][j]]) v / max(norm(v), 1e-30),
        turn = local ? pcg_axis_angle(col(2), r[2]) * pcg_axis_angle(col(1), r[1]) * pcg_axis_angle(col(0), r[0])
                     : pcg_euler(r),
        at = local ? l * pivot + pcg_origin(m) : pivot)
    pcg_about(at, turn) * m;

//@ pcg_align_euler: pcg_euler pcg_axis_angle
// Align Euler to Vector, pivot Auto (node_fn_align_euler_to_vector.cc), degrees in and out: the
// rotation turned by `factor` of the way so that its local axis (0, 1, 2) points along v, and
// mat3_normalized_to_eul's choice of the smaller of its two solutions.
function pcg_align_euler(r, factor, v, axis) = norm(v) == 0 ? r : let(
    old = pcg_euler(r),
    from = [old[0][axis], old[1][axis], old[2][axis]],
    to = v / norm(v),
    k0 = cross(from, to),
    k1 = norm(k0) != 0 ? k0 : norm(cross(from, [1, 0, 0])) != 0 ? cross(from, [1, 0, 0]) : cross(from, [0, 1, 0]),
    full = from * to >= 0 ? 2 * asin(min(1, norm(from - to) / 2)) : 180 - 2 * asin(min(1, norm(-from - to) / 2)),
    m = pcg_axis_angle(k1 / norm(k1), factor * full) * old,
    cy = sqrt(m[0][0] * m[0][0] + m[1][0] * m[1][0]),
    e1 = cy > 16 * 1.1920929e-07 ? [atan2(m[2][1], m[2][2]), atan2(-m[2][0], cy), atan2(m[1][0], m[0][0])]
        : [atan2(-m[1][2], m[1][1]), atan2(-m[2][0], cy), 0],
    e2 = cy > 16 * 1.1920929e-07 ? [atan2(-m[2][1], -m[2][2]), atan2(-m[2][0], -cy), atan2(-m[1][0], -m[0][0])] : e1)
    abs(e1[0]) + abs(e1[1]) + abs(e1[2]) > abs(e2[0]) + abs(e2[1]) + abs(e2[2]) ? e2 : e1;

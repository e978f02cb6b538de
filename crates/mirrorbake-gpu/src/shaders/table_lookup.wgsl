// table_lookup.wgsl: the render-time lookup of paper 2.2 (SPEC steps 4–6), mirroring
// SampleLayout::cell and BakedMesh::lookup_with_k1 of mirrorbake-core statement for statement.
//
// Bindings (group 1):
//   0  table_samples     storage array<u32>: sample v·S + s packed as k << 16 | exit index;
//                        after the V·S samples, per vertex 2·⌈cells / 64⌉ words of one bit per
//                        sample cell: the cell's four corners all have k = 1
//                        (mirrorbake_core::table::k1::k1_cell_bits)
//   1  exit_dirs         storage array<vec4<f32>>: ExitQuantizer::decode(i).xyz for every i
//   2  vertex_normals    storage array<vec4<f32>>: unit vertex normals (the tables' frames);
//                        w = 1 where the vertex's table has a sample with k ≠ 1, else 0
//                        (BakedMesh::never_self_reflects)
//   3  vertex_positions  storage array<vec4<f32>>

@group(1) @binding(0) var<storage, read> table_samples: array<u32>;
@group(1) @binding(1) var<storage, read> exit_dirs: array<vec4<f32>>;
@group(1) @binding(2) var<storage, read> vertex_normals: array<vec4<f32>>;
@group(1) @binding(3) var<storage, read> vertex_positions: array<vec4<f32>>;

// Whether any sample of the vertex's table has k ≠ 1; the lookup of one that has none is the
// exact reflection alone.
fn may_ever_self_reflect(vertex: u32) -> bool {
    return vertex_normals[vertex].w != 0.0;
}

// The 4 corners of a sample-grid cell and their bilinear weights.
struct Cell {
    index: vec4<u32>,
    weight: vec4<f32>,
    // j · azimuths + a0 for the cell below ring j − 1 (k1_cell_bits' numbering); NO_CELL for
    // the single-ring layout
    id: u32,
}

const NO_CELL: u32 = 0xffffffffu;

fn sample_index(ring: f32, az: u32, azimuths: u32) -> u32 {
    if (ring < 0.0) {
        return 0u;
    }
    return 1u + u32(ring) * azimuths + az;
}

// SampleLayout::cell for LatLong { azimuths, rings }: below-horizon directions clamp onto it.
fn sample_cell(wo_local: vec3<f32>) -> Cell {
    let azimuths = frame.table.y;
    let rings = frame.table.z;
    let ringsf = f32(rings);
    let w = normalize_or(wo_local, vec3<f32>(0.0, 0.0, 1.0));
    let theta = acos_precise(clamp(w.z, 0.0, 1.0));
    var phi = atan2_precise(w.y, w.x);
    if (phi < 0.0) {
        phi = phi + TAU;
    }
    // Ring coordinate: −1 at the zenith, r at ring r, rings − 1 at the horizon
    let c = clamp(theta / (HALF_PI / ringsf) - 1.0, -1.0, ringsf - 1.0);
    let r0 = max(min(floor(c), ringsf - 2.0), -1.0);
    let fr = clamp(c - r0, 0.0, 1.0);
    let a = phi / (TAU / f32(azimuths));
    let a0f = floor(a);
    let fa = a - a0f;
    let na = i32(azimuths);
    let a0 = u32(((i32(a0f) % na) + na) % na);
    let a1 = (a0 + 1u) % azimuths;
    var cell: Cell;
    if (rings == 1u) {
        // Only the zenith and the horizon: θ interpolates between them
        let fr1 = clamp(theta / HALF_PI, 0.0, 1.0);
        cell.index = vec4<u32>(0u, 0u, sample_index(0.0, a0, azimuths), sample_index(0.0, a1, azimuths));
        cell.weight = vec4<f32>((1.0 - fr1) * (1.0 - fa), (1.0 - fr1) * fa, fr1 * (1.0 - fa), fr1 * fa);
        cell.id = NO_CELL;
        return cell;
    }
    let r1 = r0 + 1.0;
    cell.index = vec4<u32>(
        sample_index(r0, a0, azimuths),
        sample_index(r0, a1, azimuths),
        sample_index(r1, a0, azimuths),
        sample_index(r1, a1, azimuths),
    );
    cell.weight = vec4<f32>((1.0 - fr) * (1.0 - fa), (1.0 - fr) * fa, fr * (1.0 - fa), fr * fa);
    cell.id = u32(r0 + 1.0) * azimuths + a0;
    return cell;
}

// Whether the cell's four corners at `vertex` all have k = 1 (one fetch: the bits after the
// samples), so the lookup needs none of their samples.
fn cell_all_k1(vertex: u32, cell: Cell) -> bool {
    if (cell.id == NO_CELL) {
        return false;
    }
    let words = 2u * ((frame.table.y * frame.table.z + 63u) / 64u);
    let bits = table_samples[frame.table.w * frame.table.x + vertex * words + cell.id / 32u];
    return ((bits >> (cell.id % 32u)) & 1u) != 0u;
}

// Whether local direction w lies in a texel of the vertex's hemi-octahedral map all of whose
// cells have four k = 1 corners (k1::k1_texel_bits): one division and one fetch
// where the cell takes two square roots, a division and two polynomials. The map's cells are
// the CPU's; this lookup's own cell can differ from those only within round-off of a cell
// edge, where the corners that differ weigh nothing.
fn texel_all_k1(vertex: u32, w: vec3<f32>) -> bool {
    let sum = abs(w.x) + abs(w.y) + max(w.z, 0.0);
    if (!(sum > 0.0)) {
        return false;
    }
    let scale = 8.0 / sum;
    let a = min(u32(max((w.x + w.y) * scale + 8.0, 0.0)), 15u);
    let b = min(u32(max((w.x - w.y) * scale + 8.0, 0.0)), 15u);
    let t = a * 16u + b;
    let cell_words = 2u * ((frame.table.y * frame.table.z + 63u) / 64u);
    let bits = table_samples[frame.table.w * (frame.table.x + cell_words) + vertex * 8u + t / 32u];
    return ((bits >> (t % 32u)) & 1u) != 0u;
}

// Up to four groups of one bounce count k each: W_g, k, d_g (world; zero when trapped).
struct Lookup {
    weight: vec4<f32>,
    k: vec4<u32>,
    dir: array<vec3<f32>, 4>,
    len: u32,
}

// BakedMesh::lookup_with_k1: the corners of wo's cell in the vertex frame, grouped by k;
// k = 1 corners use k1_dir (the exact reflection), k ≥ 2 their quantized exit direction.
fn table_lookup(vertex: u32, wo_world: vec3<f32>, k1_dir: vec3<f32>) -> Lookup {
    let f = frame_from_normal(vertex_normals[vertex].xyz);
    let wo_local = to_local(f, wo_world);
    var out: Lookup;
    out.weight = vec4<f32>(0.0);
    out.k = vec4<u32>(0u);
    out.len = 0u;
    // A texel whose cells are all k = 1: the k = 1 group alone, weight 1 (as the CPU's
    // table-pixel shortcuts)
    if (texel_all_k1(vertex, wo_local)) {
        out.weight.x = 1.0;
        out.k.x = 1u;
        out.dir[0] = k1_dir;
        out.len = 1u;
        return out;
    }
    let cell = sample_cell(wo_local);
    let base = vertex * frame.table.x;
    // A cell of four k = 1 corners is the k = 1 group alone: its samples are not fetched (the
    // same sums follow, so the same bits)
    let all_k1 = cell_all_k1(vertex, cell);
    // Group the corners by k: d_g = Σ w_i d_i, W_g = Σ w_i
    for (var i = 0u; i < 4u; i = i + 1u) {
        let w = cell.weight[i];
        if (w <= 0.0) {
            continue;
        }
        var packed = 1u << 16u;
        if (!all_k1) {
            packed = table_samples[base + cell.index[i]];
        }
        let ks = packed >> 16u;
        var d = vec3<f32>(0.0);
        if (ks == 1u) {
            d = k1_dir;
        } else if (ks != TRAPPED_K) {
            d = exit_dirs[packed & 0xffffu].xyz;
        }
        var found = false;
        for (var g = 0u; g < out.len; g = g + 1u) {
            if (out.k[g] == ks) {
                out.weight[g] = out.weight[g] + w;
                out.dir[g] = out.dir[g] + w * d;
                found = true;
                break;
            }
        }
        if (!found) {
            out.weight[out.len] = w;
            out.k[out.len] = ks;
            out.dir[out.len] = w * d;
            out.len = out.len + 1u;
        }
    }
    // d_g = normalize(Σ w_i d_i); a zero sum (opposite exits cancelled) falls back to the
    // exact reflection, the only direction the group can stand for
    for (var g = 0u; g < out.len; g = g + 1u) {
        var d = normalize_or(out.dir[g], vec3<f32>(0.0));
        if (out.k[g] != TRAPPED_K && all(d == vec3<f32>(0.0))) {
            d = k1_dir;
        }
        out.dir[g] = d;
    }
    return out;
}

// Σ_g W_g L_env(d_g), trapped groups black.
fn lookup_radiance(l: Lookup) -> vec3<f32> {
    var groups = l;
    var sum = vec3<f32>(0.0);
    for (var g = 0u; g < groups.len; g = g + 1u) {
        if (groups.k[g] != TRAPPED_K) {
            sum = sum + groups.weight[g] * later_reflectance(groups.k[g]) * env_radiance(groups.dir[g]);
        }
    }
    return sum;
}

/**
 * `table-pixel`'s shortcuts past the lookup, as mirrorbake-core's table/k1.rs makes them for the
 * CPU renderer: most of a fragment's corner lookups fall in a sample cell whose four corners
 * are all k = 1, where the lookup is the k = 1 group alone (weight 1, the fragment's own
 * reflection) and needs neither the corners' table fetches nor the grouping. Two tests say so,
 * cheapest first; each only ever says "surely k = 1" where the cell the lookup finds has four
 * k = 1 corners (test/shortcuts.test.mjs), and where it cannot tell, the next one runs:
 *
 *   a cone per vertex (K1Cone): two dot products, no frame and no angles; it holds every view
 *     direction above the vertex's tangent plane whose cell has a k ≠ 1 corner;
 *   the cell's own bit (k1_cell_bits): one fetch where the four corners take four.
 *
 * The CPU's third test, a 16 × 16 bitmap per vertex over a hemi-octahedral map of its frame
 * (one division instead of the cell's angles), was ported and measured here too: no faster on
 * SwiftShader (3.14 / 3.27 × envmap with it against 2.98 / 3.29 × without, teapot), where the
 * cell's angles are not what the lookup costs; so it is not carried.
 *
 * Pure JavaScript, computed once when a material is made (the GLB carries only the table).
 */

const HALF_PI = Math.PI / 2;
const TAU = 2 * Math.PI;
/** Past this many cells the caps and the walk over a vertex's cells would cost more than they save (k1.rs). */
const MAX_CONE_CELLS = 64 * 64;
/** Points along each cell edge whose farthest gives a cap's radius (k1.rs). */
const EDGE_POINTS = 9;
/** A cone's cosine that holds nothing (a vertex that never self-reflects) and one that holds everything. */
export const CONE_HOLDS_NOTHING = 2;
export const CONE_HOLDS_EVERYTHING = - 2;

/** Cells of the table's sample grid: `rings` bands from the zenith down, `azimuths` each. */
function cellCount( table ) {

	return table.sampleRings * table.sampleAzimuths;

}

/** u32 words of a vertex's cell bits. */
export function cellWordsPerVertex( table ) {

	return Math.ceil( cellCount( table ) / 32 );

}

/**
 * Per vertex, one bit per sample cell (bit j · azimuths + a: the cell below ring j − 1, −1 the
 * zenith, at azimuth a, as the shaders' mbCell numbers it) set where the cell's four corner
 * samples all have k = 1. Zero for a vertex that never self-reflects and for the single-ring
 * layout (which has no such cells). Returns the words, `cellWordsPerVertex( table )` a vertex.
 */
export function k1CellBits( table ) {

	const { sampleAzimuths: azimuths, sampleRings: rings, mask, wordsPerVertex } = table;
	const words = cellWordsPerVertex( table );
	const bits = new Uint32Array( words * table.vertexCount );
	if ( rings < 2 ) return bits;
	// Sample index of ring r (−1: the zenith), azimuth a
	const index = ( r, a ) => r < 0 ? 0 : 1 + r * azimuths + ( a % azimuths );
	// A sample has k = 1 exactly where its mask bit is clear (flag-only tables alike)
	const k1 = new Uint8Array( table.sampleCount );
	for ( let v = 0; v < table.vertexCount; v ++ ) {

		if ( ! table.vertexSelfReflects[ v ] ) continue;
		for ( let s = 0; s < table.sampleCount; s ++ ) k1[ s ] = ( ( mask[ v * wordsPerVertex + ( s >>> 5 ) ] >>> ( s & 31 ) ) & 1 ) ^ 1;
		for ( let j = 0; j < rings; j ++ ) {

			const r = j - 1;
			for ( let a = 0; a < azimuths; a ++ ) {

				if ( k1[ index( r, a ) ] && k1[ index( r, a + 1 ) ] && k1[ index( r + 1, a ) ] && k1[ index( r + 1, a + 1 ) ] ) {

					const c = j * azimuths + a;
					bits[ v * words + ( c >>> 5 ) ] |= 1 << ( c & 31 );

				}

			}

		}

	}

	return bits;

}

/**
 * Each cell's cap in the vertex's frame: its middle direction and a radius (rad) that holds
 * every direction of the cell: the farthest of EDGE_POINTS points along each edge plus half
 * the longest step between them.
 */
function cellCaps( table ) {

	const { sampleAzimuths: azimuths, sampleRings: rings } = table;
	const dTheta = HALF_PI / rings, dPhi = TAU / azimuths;
	const local = ( theta, phi ) => [ Math.sin( theta ) * Math.cos( phi ), Math.sin( theta ) * Math.sin( phi ), Math.cos( theta ) ];
	const caps = [];
	for ( let c = 0; c < rings * azimuths; c ++ ) {

		const t0 = Math.floor( c / azimuths ) * dTheta, p0 = ( c % azimuths ) * dPhi;
		const centre = local( t0 + 0.5 * dTheta, p0 + 0.5 * dPhi );
		const steps = EDGE_POINTS - 1;
		let far = 0;
		for ( let i = 0; i < EDGE_POINTS; i ++ ) {

			const f = i / steps;
			for ( const q of [ local( t0 + f * dTheta, p0 ), local( t0 + f * dTheta, p0 + dPhi ), local( t0, p0 + f * dPhi ), local( t0 + dTheta, p0 + f * dPhi ) ] ) {

				far = Math.max( far, Math.acos( Math.min( 1, Math.max( - 1, dot( q, centre ) ) ) ) );

			}

		}

		const step = Math.max( dTheta / steps, dPhi / steps * Math.sin( Math.min( t0 + dTheta, HALF_PI ) ) );
		caps.push( { centre, radius: far + 0.5 * step } );

	}

	return caps;

}

function dot( a, b ) {

	return a[ 0 ] * b[ 0 ] + a[ 1 ] * b[ 1 ] + a[ 2 ] * b[ 2 ];

}

function normalize( a ) {

	const l = Math.hypot( a[ 0 ], a[ 1 ], a[ 2 ] );
	return l > 0 ? [ a[ 0 ] / l, a[ 1 ] / l, a[ 2 ] / l ] : [ 0, 0, 0 ];

}

/**
 * Each vertex's cone, 4 floats: its axis in the object's space and the cosine of its
 * half-angle. A view direction `wo` (unit, toward the viewer) with wo · axis < cos and
 * wo · n ≥ 0 (above the vertex's tangent plane; below it a direction's cell is that of its
 * projection on the horizon, which the cone does not bound) falls in a cell whose four corners
 * are all k = 1. The axis is the mean of the caps' centres of the vertex's cells with a k ≠ 1
 * corner, the half-angle the farthest cap's edge from it plus 1e-3 rad (against the shader's
 * f32 angles), its cosine rounded down. CONE_HOLDS_NOTHING for a vertex that never
 * self-reflects; CONE_HOLDS_EVERYTHING where the caps spread over half the sphere, for a
 * single ring and past MAX_CONE_CELLS cells.
 *
 * @param {import('./MirrorBakeTable.js').MirrorBakeTable} table
 * @param {Uint32Array} cellBits `k1CellBits( table )`
 * @param {ArrayLike<number>} normal NORMAL, 3 a vertex
 * @param {ArrayLike<number>} tangent TANGENT, 4 a vertex: with the normal, the frame the bake
 *   used, which the shaders' mbFrame builds (b = cross( n, t ) · w)
 */
export function k1Cones( table, cellBits, normal, tangent ) {

	const cones = new Float32Array( 4 * table.vertexCount );
	const { sampleAzimuths: azimuths, sampleRings: rings } = table;
	const coned = rings >= 2 && cellCount( table ) <= MAX_CONE_CELLS;
	// The caps' centres flat (x, y, z per cell); a ring's caps share their radius. This runs
	// for every vertex when a material is made: plain loops over typed arrays
	const caps = coned ? cellCaps( table ) : [];
	const centres = Float64Array.from( caps.flatMap( ( cap ) => cap.centre ) );
	const words = cellWordsPerVertex( table );
	for ( let v = 0; v < table.vertexCount; v ++ ) {

		const out = 4 * v;
		cones[ out + 2 ] = 1;
		if ( ! table.vertexSelfReflects[ v ] ) {

			cones[ out + 3 ] = CONE_HOLDS_NOTHING;
			continue;

		}

		cones[ out + 3 ] = CONE_HOLDS_EVERYTHING;
		if ( ! coned ) continue;
		// The mean of the centres of the vertex's cells with a k ≠ 1 corner (bit clear)
		const base = v * words;
		let x = 0, y = 0, z = 0;
		for ( let c = 0; c < caps.length; c ++ ) {

			if ( ( cellBits[ base + ( c >>> 5 ) ] >>> ( c & 31 ) ) & 1 ) continue;
			x += centres[ 3 * c ];
			y += centres[ 3 * c + 1 ];
			z += centres[ 3 * c + 2 ];

		}

		const length = Math.hypot( x, y, z );
		if ( length === 0 ) continue;
		x /= length;
		y /= length;
		z /= length;
		// The farthest cap's edge from the axis: per ring, the cap of the least cosine
		let half = 0;
		for ( let j = 0; j < rings; j ++ ) {

			// (Infinity: the ring has none; a lone cell's cosine can round past 1, so it is clamped)
			let least = Infinity;
			for ( let c = j * azimuths; c < ( j + 1 ) * azimuths; c ++ ) {

				if ( ! ( ( cellBits[ base + ( c >>> 5 ) ] >>> ( c & 31 ) ) & 1 ) ) least = Math.min( least, centres[ 3 * c ] * x + centres[ 3 * c + 1 ] * y + centres[ 3 * c + 2 ] * z );

			}

			if ( least !== Infinity ) half = Math.max( half, Math.acos( Math.min( 1, Math.max( - 1, least ) ) ) + caps[ j * azimuths ].radius );

		}

		half += 1e-3;
		if ( half >= Math.PI ) continue;
		// The local axis to the object's space through the shaders' frame
		const { n, t, b } = vertexFrame( normal, tangent, v );
		const world = normalize( [ t[ 0 ] * x + b[ 0 ] * y + n[ 0 ] * z, t[ 1 ] * x + b[ 1 ] * y + n[ 1 ] * z, t[ 2 ] * x + b[ 2 ] * y + n[ 2 ] * z ] );
		cones.set( world, out );
		// Rounded down by 1e-6, far more than the f32 it is stored in rounds it by (6e-8)
		cones[ out + 3 ] = Math.cos( half ) - 1e-6;

	}

	return cones;

}

/** Vertex v's frame (t, b, n) as the shaders' mbFrame builds it from NORMAL and TANGENT. */
export function vertexFrame( normal, tangent, v ) {

	const n = [ normal[ 3 * v ], normal[ 3 * v + 1 ], normal[ 3 * v + 2 ] ];
	const t = [ tangent[ 4 * v ], tangent[ 4 * v + 1 ], tangent[ 4 * v + 2 ] ], w = tangent[ 4 * v + 3 ];
	const b = [ ( n[ 1 ] * t[ 2 ] - n[ 2 ] * t[ 1 ] ) * w, ( n[ 2 ] * t[ 0 ] - n[ 0 ] * t[ 2 ] ) * w, ( n[ 0 ] * t[ 1 ] - n[ 1 ] * t[ 0 ] ) * w ];
	return { t, b, n };

}


/**
 * The render-time lookup of the paper (SPEC steps 4–6) in GLSL ES 3.00, statement for statement
 * as mirrorbake-core's SampleLayout::cell and BakedMesh::lookup_with_k1 (and the WGSL port in
 * crates/mirrorbake-gpu/src/shaders/table_lookup.wgsl), over the extension's texture layout:
 *
 *   mbMask        R32UI, V·W words: bit b of word w of vertex v is set where sample 32w + b has k ≠ 1
 *   mbWordOffsets R32UI, V·W words: entry index of the word's first flagged sample
 *   mbEntries     R32UI: per flagged sample k << 16 | exit index
 *
 * table-pixel's shortcuts past the lookup (MirrorBakeShortcuts.js, as the CPU's table/k1.rs):
 *
 *   mbK1Cells     R32UI, V·MB_CELL_WORDS words: bit j · azimuths + a is set where the cell below
 *                 ring j − 1 at azimuth a has four k = 1 corners
 *   mbK1Cones     RGBA32F, per vertex: a cone (axis, cosine of its half-angle) that holds every
 *                 view direction above the tangent plane whose cell has a k ≠ 1 corner
 *
 * hybrid's direction masks (MB_DIRECTION_MASKS; mirrorbake_core::visibility, and its WGSL port
 * crates/mirrorbake-gpu/src/shaders/direction_masks.wgsl, line for line):
 *
 *   mbMaskIndex   R32UI, 2 per triangle: pool entry of triangle t's side (2t + side, 0 the front)
 *   mbMaskWords   R32UI, 8 per pool entry: bit c % 32 of word 8e + c / 32 is cell c of entry e
 *
 * and the vertex data of vertex.glsl.js.
 * Expects envObject( d ) (a direction of the object's space → radiance) and vertex.glsl.js first.
 * Defines: MB_WORDS (W), MB_AZIMUTHS, MB_RINGS (sample grid), MB_EXIT_AZIMUTHS, MB_EXIT_RINGS,
 * MB_CELL_WORDS (mbK1Cells' words a vertex), MB_NO_LOOKUP_SHORTCUTS (every corner takes the full
 * lookup, to compare), MB_FLAG_ONLY when the table holds flags only, MB_DIRECTION_MASKS when it has direction masks
 * and hybrid uses them.
 */
export const table = /* glsl */`
#define MB_TRAPPED 0u

uniform highp usampler2D mbMask;
uniform highp usampler2D mbWordOffsets;
uniform highp usampler2D mbEntries;
uniform highp usampler2D mbK1Cells;
uniform highp sampler2D mbK1Cones;

// Set bits of x (GLSL ES 3.00 has no bitCount)
uint mbPopcount( uint x ) {
	x = x - ( ( x >> 1u ) & 0x55555555u );
	x = ( x & 0x33333333u ) + ( ( x >> 2u ) & 0x33333333u );
	return ( ( ( x + ( x >> 4u ) ) & 0x0f0f0f0fu ) * 0x01010101u ) >> 24u;
}

// Whether any sample of the vertex has k ≠ 1; a vertex with none looks up the exact reflection
bool mbMayEverSelfReflect( uint v ) {
	return mbFetchF( mbNormals, v ).w != 0.0;
}

// (k, exit index) of sample s of vertex v
uvec2 mbSample( uint v, uint s ) {
	uint word = v * uint( MB_WORDS ) + s / 32u;
	uint bit = s % 32u;
	uint m = mbFetchU( mbMask, word );
	if ( ( ( m >> bit ) & 1u ) == 0u ) return uvec2( 1u, 0u );
#ifdef MB_FLAG_ONLY
	return uvec2( MB_TRAPPED, 0u );
#else
	uint rank = mbFetchU( mbWordOffsets, word ) + mbPopcount( m & ( ( 1u << bit ) - 1u ) );
	uint e = mbFetchU( mbEntries, rank );
	return uvec2( e >> 16u, e & 0xffffu );
#endif
}

// ExitQuantizer::decode: index 0 is +Y, the last −Y, ring r and azimuth a at 1 + r · azimuths + a
vec3 mbExitDir( uint i ) {
	uint count = uint( MB_EXIT_AZIMUTHS * MB_EXIT_RINGS + 2 );
	if ( i == 0u ) return vec3( 0.0, 1.0, 0.0 );
	if ( i >= count - 1u ) return vec3( 0.0, - 1.0, 0.0 );
	uint ring = ( i - 1u ) / uint( MB_EXIT_AZIMUTHS );
	uint az = ( i - 1u ) % uint( MB_EXIT_AZIMUTHS );
	return uvToDir( vec2( float( az ) / float( MB_EXIT_AZIMUTHS ), float( ring + 1u ) / float( MB_EXIT_RINGS + 1 ) ) );
}


uint mbSampleIndex( float ring, uint az ) {
	return ring < 0.0 ? 0u : 1u + uint( ring ) * uint( MB_AZIMUTHS ) + az;
}

// SampleLayout::cell: the 4 corners of the grid cell around wo_local and their bilinear weights
// (directions below the horizon clamp onto it; the cell under the zenith is a triangle), and the
// cell's number in mbK1Cells
void mbCell( vec3 woLocal, out uvec4 index, out vec4 weight, out uint cell ) {
	float rings = float( MB_RINGS );
	vec3 w = normalizeOr( woLocal, vec3( 0.0, 0.0, 1.0 ) );
	float theta = acosPrecise( clamp( w.z, 0.0, 1.0 ) );
	float phi = atan2Precise( w.y, w.x );
	if ( phi < 0.0 ) phi += MB_TAU;
	float a = phi / ( MB_TAU / float( MB_AZIMUTHS ) );
	float a0f = floor( a );
	float fa = a - a0f;
	int na = MB_AZIMUTHS;
	uint a0 = uint( ( ( int( a0f ) % na ) + na ) % na );
	uint a1 = ( a0 + 1u ) % uint( MB_AZIMUTHS );
#if MB_RINGS == 1
	float fr = clamp( theta / MB_HALF_PI, 0.0, 1.0 );
	index = uvec4( 0u, 0u, mbSampleIndex( 0.0, a0 ), mbSampleIndex( 0.0, a1 ) );
	cell = a0;
#else
	// Ring coordinate: −1 at the zenith, r at ring r, rings − 1 at the horizon
	float c = clamp( theta / ( MB_HALF_PI / rings ) - 1.0, - 1.0, rings - 1.0 );
	float r0 = max( min( floor( c ), rings - 2.0 ), - 1.0 );
	float fr = clamp( c - r0, 0.0, 1.0 );
	index = uvec4( mbSampleIndex( r0, a0 ), mbSampleIndex( r0, a1 ), mbSampleIndex( r0 + 1.0, a0 ), mbSampleIndex( r0 + 1.0, a1 ) );
	cell = uint( r0 + 1.0 ) * uint( MB_AZIMUTHS ) + a0;
#endif
	weight = vec4( ( 1.0 - fr ) * ( 1.0 - fa ), ( 1.0 - fr ) * fa, fr * ( 1.0 - fa ), fr * fa );
}

// Whether cell number cell of vertex v has four k = 1 corners (never for a single ring: its bits are zero)
bool mbCellAllK1( uint v, uint cell ) {
	return ( ( mbFetchU( mbK1Cells, v * uint( MB_CELL_WORDS ) + cell / 32u ) >> ( cell % 32u ) ) & 1u ) != 0u;
}

// K1Cone::surely_k1: whether view direction wo (unit) surely falls in an all-k = 1 cell of
// vertex v, by the vertex's flag (it never self-reflects) or its cone; two fetches, no angles
bool mbSurelyK1ByCone( uint v, vec3 wo ) {
	vec4 n = mbFetchF( mbNormals, v );
	if ( n.w == 0.0 ) return true;
#ifdef MB_NO_LOOKUP_SHORTCUTS
	return false;
#else
	vec4 cone = mbFetchF( mbK1Cones, v );
	return dot( wo, cone.xyz ) < cone.w && dot( wo, n.xyz ) >= 0.0;
#endif
}

// Up to four groups of one bounce count each: W_g, k, d_g (zero when trapped)
struct MBLookup {
	vec4 weight;
	uvec4 k;
	vec3 dir[ 4 ];
	int len;
};

// wo in vertex v's frame
vec3 mbToLocal( uint v, vec3 wo ) {
	vec3 t, b, n;
	mbFrame( v, t, b, n );
	return vec3( dot( wo, t ), dot( wo, b ), dot( wo, n ) );
}

// Whether the lookup may stop at a cell with four k = 1 corners: it is then the k = 1 group
// alone, weight 1 (as the CPU's shortcut), for one fetch where the corners take four
bool mbCellShortcut( uint v, uint cell ) {
#ifdef MB_NO_LOOKUP_SHORTCUTS
	return false;
#else
	return mbCellAllK1( v, cell );
#endif
}

// BakedMesh::lookup_in_cell: the corners of the view direction's cell (mbCell) grouped
// by k; k = 1 corners take k1Dir (the exact reflection), k ≥ 2 their quantized exit direction
MBLookup mbLookupInCell( uint v, uvec4 index, vec4 weight, vec3 k1Dir ) {
	MBLookup l;
	l.weight = vec4( 0.0 );
	l.k = uvec4( 0u );
	l.len = 0;
	for ( int g = 0; g < 4; g ++ ) l.dir[ g ] = vec3( 0.0 );
	for ( int i = 0; i < 4; i ++ ) {
		float w = weight[ i ];
		if ( w <= 0.0 ) continue;
		uvec2 ke = mbSample( v, index[ i ] );
		vec3 d = ke.x == 1u ? k1Dir : ( ke.x == MB_TRAPPED ? vec3( 0.0 ) : mbExitDir( ke.y ) );
		bool found = false;
		for ( int g = 0; g < 4; g ++ ) {
			if ( g < l.len && l.k[ g ] == ke.x ) {
				l.weight[ g ] += w;
				l.dir[ g ] += w * d;
				found = true;
			}
		}
		if ( ! found ) {
			for ( int g = 0; g < 4; g ++ ) {
				if ( g == l.len ) {
					l.weight[ g ] = w;
					l.k[ g ] = ke.x;
					l.dir[ g ] = w * d;
				}
			}
			l.len ++;
		}
	}
	// d_g = normalize(Σ w_i d_i); a zero sum (opposite exits cancelled) falls back to the exact
	// reflection, the only direction the group can stand for
	for ( int g = 0; g < 4; g ++ ) {
		if ( g >= l.len ) continue;
		vec3 d = normalizeOr( l.dir[ g ], vec3( 0.0 ) );
		if ( l.k[ g ] != MB_TRAPPED && d == vec3( 0.0 ) ) d = k1Dir;
		l.dir[ g ] = d;
	}
	return l;
}

// BakedMesh::lookup_with_k1: wo's cell in the vertex frame, its corners grouped by k
MBLookup mbLookup( uint v, vec3 wo, vec3 k1Dir ) {
	vec3 w = mbToLocal( v, wo );
	uvec4 index;
	vec4 weight;
	uint cell;
	mbCell( w, index, weight, cell );
	if ( mbCellShortcut( v, cell ) ) {
		MBLookup l;
		l.weight = vec4( 1.0, 0.0, 0.0, 0.0 );
		l.k = uvec4( 1u, 0u, 0u, 0u );
		l.dir[ 0 ] = k1Dir;
		for ( int g = 1; g < 4; g ++ ) l.dir[ g ] = vec3( 0.0 );
		l.len = 1;
		return l;
	}
	return mbLookupInCell( v, index, weight, k1Dir );
}

// Σ_g W_g L_env(d_g), trapped groups black
vec3 mbLookupRadiance( MBLookup l ) {
	vec3 sum = vec3( 0.0 );
	for ( int g = 0; g < 4; g ++ ) {
		if ( g < l.len && l.k[ g ] != MB_TRAPPED ) sum += l.weight[ g ] * mbLaterReflectance( l.k[ g ] ) * envObject( l.dir[ g ] );
	}
	return sum;
}

// hybrid's flag, BakedMesh::may_self_reflect_dilated with dilation 0: any of the 4 corners of
// wo's cell (whatever their weight) with k ≠ 1, which is the cell's bit clear
bool mbMaySelfReflect( uint v, vec3 wo ) {
	if ( ! mbMayEverSelfReflect( v ) ) return false;
	uvec4 index;
	vec4 weight;
	uint cell;
	mbCell( mbToLocal( v, wo ), index, weight, cell );
#if MB_RINGS == 1
	for ( int i = 0; i < 4; i ++ ) {
		uint s = index[ i ];
		uint m = mbFetchU( mbMask, v * uint( MB_WORDS ) + s / 32u );
		if ( ( ( m >> ( s % 32u ) ) & 1u ) != 0u ) return true;
	}
	return false;
#else
	return ! mbCellAllK1( v, cell );
#endif
}

#ifdef MB_DIRECTION_MASKS
// hybrid's conservative flag: per triangle and side, a 256-bit mask of the directions (cells of
// the hemi-octahedral 16 × 16 grid in the triangle's own frame) in which a mirror ray leaving it
// may hit the object again (docs/hybrid.md says why it cannot miss)
uniform highp usampler2D mbMaskIndex;
uniform highp usampler2D mbMaskWords;

#define MB_MASK_GRID 16u
#define MB_MASK_EMPTY 0u
#define MB_MASK_FULL 1u
#define MB_NO_CELL 0xffffffffu

// glam's normalize_or_zero: v · (1 / |v|), or 0 when that is not finite
vec3 mbNormalizeOrZero( vec3 v ) {
	float len = length( v );
	float rcp = 1.0 / len;
	if ( len > 0.0 && rcp > 0.0 && rcp <= 3.4e38 ) return v * rcp;
	return vec3( 0.0 );
}

// visibility::cell_of_local: the cell of a direction in the triangle's frame (z ≥ 0), or
// MB_NO_CELL below the horizon
uint mbCellOfLocal( vec3 d ) {
	if ( ! ( d.z >= 0.0 ) ) return MB_NO_CELL;
	float s = abs( d.x ) + abs( d.y ) + d.z;
	if ( ! ( s > 0.0 ) ) return MB_NO_CELL;
	float u = d.x / s;
	float v = d.y / s;
	float halfGrid = float( MB_MASK_GRID ) * 0.5;
	// Rust's "as u32" saturates: negatives to 0
	uint i = min( uint( max( ( u + v + 1.0 ) * halfGrid, 0.0 ) ), MB_MASK_GRID - 1u );
	uint j = min( uint( max( ( v - u + 1.0 ) * halfGrid, 0.0 ) ), MB_MASK_GRID - 1u );
	return j * MB_MASK_GRID + i;
}

// DirectionMasks::may_hit for triangle tri with vertices p0, p1, p2 (the mesh's winding), the ray
// leaving side (0 front, 1 back) along r (the object's space, the masks' own, unit)
bool mbMaskMayHit( uint tri, uint side, vec3 p0, vec3 p1, vec3 p2, vec3 r ) {
	uint e = mbFetchU( mbMaskIndex, 2u * tri + side );
	if ( e == MB_MASK_FULL ) return true;
	// triangle_frame
	vec3 n = mbNormalizeOrZero( cross( p1 - p0, p2 - p0 ) );
	vec3 x = mbNormalizeOrZero( p1 - p0 );
	if ( n == vec3( 0.0 ) || x == vec3( 0.0 ) ) return true;
	vec3 z = side == 1u ? - n : n;
	x = mbNormalizeOrZero( x - z * dot( x, z ) );
	if ( x == vec3( 0.0 ) ) return true;
	// Still below the horizon is traced: the mask covers the hemisphere only
	if ( e == MB_MASK_EMPTY ) return ! ( dot( r, z ) >= 0.0 );
	vec3 y = cross( z, x );
	uint c = mbCellOfLocal( vec3( dot( r, x ), dot( r, y ), dot( r, z ) ) );
	if ( c == MB_NO_CELL ) return true;
	return ( ( mbFetchU( mbMaskWords, e * 8u + c / 32u ) >> ( c % 32u ) ) & 1u ) != 0u;
}
#endif
`;

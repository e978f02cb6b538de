/**
 * table-vertex's per-vertex pass (the paper's evaluation: the lookup once per vertex per frame),
 * as TableVertex::prepare in crates/mirrorbake-render/src/modes/table_vertex.rs. One fragment per
 * vertex of a float target: location 0 holds the radiance Σ_g W_g L(d_g) and, in w, the one
 * bounce count of the lookup (−1 when it has several groups); location 1 that group's exit
 * direction, for the fragment shader to interpolate where all three corners agree.
 */
import { common } from './common.glsl.js';
import { table } from './table.glsl.js';
import { vertex } from './vertex.glsl.js';

export const vertexLookupVertexShader = /* glsl */`
void main() {
	gl_Position = vec4( position.xy, 0.0, 1.0 );
}
`;

export const vertexLookupFragmentShader = /* glsl */`
precision highp float;
precision highp int;

${common}

// Directions of the object's space → the environment map's frame: the object's rotation, then
// the inverse of the environment's rotation about +Y (EnvMap::to_map)
uniform mat3 mbObjectToEnv;
uniform vec3 mbEye;
uniform int mbVertexCount;

vec3 envObject( vec3 d ) {
	return envRadiance( mbObjectToEnv * d );
}

${vertex}
${table}

layout( location = 0 ) out highp vec4 mbColor;
layout( location = 1 ) out highp vec4 mbDirection;

void main() {
	ivec2 texel = ivec2( gl_FragCoord.xy );
	int v = texel.y * int( textureSize( mbPositions, 0 ).x ) + texel.x;
	if ( v >= mbVertexCount ) {
		mbColor = vec4( 0.0, 0.0, 0.0, - 1.0 );
		mbDirection = vec4( 0.0 );
		return;
	}
	vec3 p = mbFetchF( mbPositions, uint( v ) ).xyz;
	vec3 n = mbFetchF( mbNormals, uint( v ) ).xyz;
	vec3 wo = normalizeOr( mbEye - p, n );
	MBLookup l = mbLookup( uint( v ), wo, reflectDir( - wo, n ) );
	mbColor = vec4( mbLookupRadiance( l ), l.len == 1 ? float( l.k[ 0 ] ) : - 1.0 );
	mbDirection = vec4( l.len == 1 ? l.dir[ 0 ] : vec3( 0.0 ), 0.0 );
}
`;

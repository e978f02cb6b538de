/**
 * The mirror object's vertex and fragment shaders, one `#if` branch per mode (SPEC "Modes every
 * renderer offers"), as crates/mirrorbake-render/src/modes/*.rs shade a camera sample. All
 * geometry is in the object's own space, where the table was baked; only the directions handed
 * to the environment are turned into world space (mbObjectToWorld).
 *
 * Per expanded vertex (MirrorBakeGeometry): position, normal, mbCorners (the triangle's three
 * vertex indices), mbBary (this corner's barycentric one-hot), mbFaceNormal (the triangle's
 * geometric normal by its winding).
 */
import { BVHShaderGLSL } from 'three-mesh-bvh';
import { common } from './common.glsl.js';
import { table } from './table.glsl.js';

export const vertexShader = /* glsl */`
in vec3 mbCorners;
in vec3 mbBary;
in vec3 mbFaceNormal;

out vec3 vPosition;
out vec3 vNormal;
out vec3 vBary;
flat out uvec3 vCorners;
flat out vec3 vFaceNormal;

void main() {
	vPosition = position;
	vNormal = normal;
	vBary = mbBary;
	vCorners = uvec3( mbCorners );
	vFaceNormal = mbFaceNormal;
	gl_Position = projectionMatrix * modelViewMatrix * vec4( position, 1.0 );
}
`;

const trace = /* glsl */`
${BVHShaderGLSL.common_functions}
${BVHShaderGLSL.bvh_struct_definitions}
${BVHShaderGLSL.bvh_ray_functions}

uniform BVH mbBVH;
uniform float mbOffset;

// Tracer::follow from a first reflection at p (geometric normal ng facing the camera): reflect
// about the interpolated shading normal at every hit, offset each origin along ng toward the
// side the ray leaves from; black when still on the object after K reflections
vec3 mbTrace( vec3 p, vec3 ng, vec3 r, out int bounces ) {
	vec3 origin = p + ( dot( r, ng ) >= 0.0 ? mbOffset : - mbOffset ) * ng;
	vec3 dir = r;
	for ( int k = 1; k <= MB_MAX_BOUNCES; k ++ ) {
		uvec4 faceIndices;
		vec3 faceNormal, bary;
		float side, dist;
		bounces = k;
		if ( ! bvhIntersectFirstHit( mbBVH, origin, dir, faceIndices, faceNormal, bary, side, dist ) ) return envObject( dir );
		if ( k >= MB_MAX_BOUNCES ) return vec3( 0.0 );
		// faceNormal already faces the ray; the shading normal turns with it (two-sided mirror)
		vec3 hitP = textureSampleBarycoord( mbBVH.position, bary, faceIndices.xyz ).xyz;
		vec3 n = side * normalize( textureSampleBarycoord( mbNormals, bary, faceIndices.xyz ).xyz );
		vec3 rNext = normalize( reflectDir( dir, n ) );
		origin = hitP + ( dot( rNext, faceNormal ) >= 0.0 ? mbOffset : - mbOffset ) * faceNormal;
		dir = rNext;
	}
	return vec3( 0.0 );
}
`;

export const fragmentShader = /* glsl */`
precision highp float;
precision highp int;

${common}

uniform mat3 mbObjectToWorld;
uniform vec3 mbEye;

// A direction of the object's space, looked up in the world's environment
vec3 envObject( vec3 d ) {
	return envRadiance( mbObjectToWorld * d );
}

#ifndef MB_ENVMAP
${table}
#endif
#if defined( MB_HYBRID ) || defined( MB_RAYTRACE )
${trace}
#endif
#ifdef MB_TABLE_VERTEX
uniform highp sampler2D mbVertexRadiance;
uniform highp sampler2D mbVertexDirection;
#endif
#ifdef MB_SHOW_TRACED
uniform vec3 mbTracedTint;
#endif

in vec3 vPosition;
in vec3 vNormal;
in vec3 vBary;
flat in uvec3 vCorners;
flat in vec3 vFaceNormal;

void main() {
	// The camera sample: its ray, the shading and geometric normals facing it, the mirror direction
	vec3 d = normalize( vPosition - mbEye );
	vec3 n = normalize( vNormal );
	vec3 ng = vFaceNormal;
	bool backFacing = dot( d, ng ) > 0.0;
	if ( backFacing ) {
		n = - n;
		ng = - ng;
	}
	vec3 r = normalize( reflectDir( d, n ) );
	vec3 radiance;
	bool traced = false;

#if defined( MB_ENVMAP )
	radiance = envObject( r );

#elif defined( MB_TABLE_PIXEL )
	if ( backFacing ) {
		// The tables hold the front hemisphere only: the back of a surface gets envmap
		radiance = envObject( r );
	} else {
		// BakedMesh::blend_radiance: k = 1 groups share the exact r, read once
		float k1Weight = 0.0;
		radiance = vec3( 0.0 );
		for ( int i = 0; i < 3; i ++ ) {
			uint v = vCorners[ i ];
			float w = vBary[ i ];
			if ( ! mbMayEverSelfReflect( v ) ) {
				k1Weight += w;
				continue;
			}
			MBLookup l = mbLookup( v, - d, r );
			for ( int g = 0; g < 4; g ++ ) {
				if ( g >= l.len ) continue;
				if ( l.k[ g ] == 1u ) k1Weight += w * l.weight[ g ];
				else if ( l.k[ g ] != MB_TRAPPED ) radiance += ( w * l.weight[ g ] ) * envObject( l.dir[ g ] );
			}
		}
		if ( k1Weight > 0.0 ) radiance += k1Weight * envObject( r );
	}

#elif defined( MB_TABLE_VERTEX )
	// The per-vertex pass looked every vertex up once for this frame's eye (VertexLookupPass):
	// radiance, and the one bounce count (−1 when several) with its exit direction
	if ( backFacing ) {
		radiance = envObject( r );
	} else {
		vec4 a0 = mbFetchF( mbVertexRadiance, vCorners.x ), a1 = mbFetchF( mbVertexRadiance, vCorners.y ), a2 = mbFetchF( mbVertexRadiance, vCorners.z );
		bool single = a0.w >= 0.0 && a0.w == a1.w && a0.w == a2.w;
		if ( single && a0.w == 1.0 ) {
			radiance = envObject( r ); // all three leave after one reflection: the exact mirror
		} else if ( single && a0.w == 0.0 ) {
			radiance = vec3( 0.0 );
		} else if ( single ) {
			vec3 dir = vBary.x * mbFetchF( mbVertexDirection, vCorners.x ).xyz + vBary.y * mbFetchF( mbVertexDirection, vCorners.y ).xyz + vBary.z * mbFetchF( mbVertexDirection, vCorners.z ).xyz;
			radiance = envObject( normalizeOr( dir, r ) );
		} else {
			radiance = vBary.x * a0.rgb + vBary.y * a1.rgb + vBary.z * a2.rgb;
		}
	}

#elif defined( MB_HYBRID ) || defined( MB_RAYTRACE )
#ifdef MB_HYBRID
	// The flag: the back of a triangle (no table), a mirror direction below the triangle itself
	// (it hits the neighbours, which no vertex table knows), or a corner of the view direction's
	// cell with k ≠ 1 in any of the three vertex tables
	traced = backFacing || dot( r, ng ) < 0.0;
	for ( int i = 0; i < 3; i ++ ) traced = traced || mbMaySelfReflect( vCorners[ i ], - d );
#else
	traced = true;
#endif
	int bounces = 1;
	radiance = traced ? mbTrace( vPosition, ng, r, bounces ) : envObject( r );
#endif

	gl_FragColor = encodeOutput( radiance );
#ifdef MB_SHOW_TRACED
	// Debug view: traced samples tinted, for the traced-share readout
	gl_FragColor = traced ? vec4( mbTracedTint, 1.0 ) : vec4( 0.0, 0.0, 0.0, 1.0 );
#endif
}
`;

/**
 * The mirror object's vertex and fragment shaders, one `#if` branch per mode (SPEC "Modes every
 * renderer offers"), as crates/mirrorbake-render/src/modes/*.rs shade a camera sample. All
 * geometry is in the object's own space, where the table was baked; only the directions handed
 * to the environment are turned into its frame (mbObjectToEnv).
 *
 * Per expanded vertex (MirrorBakeGeometry): position, normal, mbCorners (the triangle's three
 * vertex indices), mbBary (this corner's barycentric one-hot), mbFaceNormal (the triangle's
 * geometric normal by its winding), mbTriangle (its index in the source geometry).
 */
import { BVHShaderGLSL } from 'three-mesh-bvh';
import { common } from './common.glsl.js';
import { table } from './table.glsl.js';
import { vertex } from './vertex.glsl.js';

export const vertexShader = /* glsl */`
in vec3 mbCorners;
in vec3 mbBary;
in vec3 mbFaceNormal;
in float mbTriangle;

out vec3 vPosition;
out vec3 vBary;
flat out uvec3 vCorners;
flat out vec3 vFaceNormal;
flat out uint vTriangle;

// The same depth in the depth pre-pass and the hybrid passes (depthFunc EQUAL)
invariant gl_Position;

void main() {
	vPosition = position;
	vBary = mbBary;
	vCorners = uvec3( mbCorners );
	vFaceNormal = mbFaceNormal;
	vTriangle = uint( mbTriangle );
	gl_Position = projectionMatrix * modelViewMatrix * vec4( position, 1.0 );
}
`;

const trace = /* glsl */`
${BVHShaderGLSL.common_functions}
${BVHShaderGLSL.bvh_ray_functions}

// three-mesh-bvh's packed BVH (MeshBVHUniformStruct's textures) as four plain sampler uniforms:
// its BVH struct of samplers makes SwiftShader (through ANGLE) read other uniforms of the shader
// as zero once the traversal loop is in
uniform highp usampler2D mbBVHIndex;
uniform highp sampler2D mbBVHPosition;
uniform highp sampler2D mbBVHBounds;
uniform highp usampler2D mbBVHContents;
uniform float mbOffset;

// Tracer::follow from a first reflection at p (geometric normal ng facing the camera): reflect
// about the interpolated shading normal at every hit, offset each origin along ng toward the
// side the ray leaves from; black when still on the object after K reflections
vec3 mbTrace( vec3 p, vec3 ng, vec3 r ) {
	vec3 origin = p + ( dot( r, ng ) >= 0.0 ? mbOffset : - mbOffset ) * ng;
	vec3 dir = r;
	// The material's reflectance over the reflections after the first, each at its own angle
	vec3 throughput = vec3( 1.0 );
	for ( int k = 1; k <= MB_MAX_BOUNCES; k ++ ) {
		uvec4 faceIndices;
		vec3 faceNormal, bary;
		float side, dist;
		if ( ! _bvhIntersectFirstHit( mbBVHPosition, mbBVHIndex, mbBVHBounds, mbBVHContents, origin, dir, faceIndices, faceNormal, bary, side, dist ) ) return throughput * envObject( dir );
		if ( k >= MB_MAX_BOUNCES ) return vec3( 0.0 );
		// faceNormal already faces the ray; the shading normal turns with it (two-sided mirror)
		vec3 hitP = textureSampleBarycoord( mbBVHPosition, bary, faceIndices.xyz ).xyz;
		vec3 n = side * normalize( textureSampleBarycoord( mbNormals, bary, faceIndices.xyz ).xyz );
		throughput *= mbReflectance( abs( dot( dir, n ) ) );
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

// Directions of the object's space → the environment map's frame: the object's rotation, then
// the inverse of the environment's rotation about +Y (EnvMap::to_map)
uniform mat3 mbObjectToEnv;
uniform vec3 mbEye;
// The camera as the CPU's CameraRays, in the object's space: forward, right × tan(fov/2) · aspect,
// up × tan(fov/2), and the viewport (x, y from the bottom, width, height) in framebuffer pixels;
// mbExactRays is false for cameras it cannot describe (then the interpolated position is used)
uniform vec3 mbRayForward;
uniform vec3 mbRayRight;
uniform vec3 mbRayUp;
uniform vec4 mbViewport;
uniform bool mbExactRays;

${vertex}

// A direction of the object's space, looked up in the world's environment
vec3 envObject( vec3 d ) {
	return envRadiance( mbObjectToEnv * d );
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

layout( location = 0 ) out highp vec4 mbColor;

in vec3 vPosition;
in vec3 vBary;
flat in uvec3 vCorners;
flat in vec3 vFaceNormal;
flat in uint vTriangle;

// The camera ray through this fragment's pixel centre (CameraRays::direction)
vec3 mbCameraRay() {
	if ( ! mbExactRays ) return normalize( vPosition - mbEye );
	float px = gl_FragCoord.x - mbViewport.x;
	float py = mbViewport.w - ( gl_FragCoord.y - mbViewport.y );
	float sx = 2.0 * px / mbViewport.z - 1.0;
	float sy = 1.0 - 2.0 * py / mbViewport.w;
	return normalize( mbRayForward + sx * mbRayRight + sy * mbRayUp );
}

void main() {
	// The camera sample where its ray meets the rasterised triangle, solved as the CPU's ray cast
	// solves it (obvhs' triangle test: e1 = p0 − p1, e2 = p2 − p0): the rasteriser's interpolated
	// barycentrics are ~1e-6 off, enough to part multi-bounce paths. Edge-on, its own stand.
	vec3 d = mbCameraRay();
	vec3 p0 = mbFetchF( mbPositions, vCorners.x ).xyz, p1 = mbFetchF( mbPositions, vCorners.y ).xyz, p2 = mbFetchF( mbPositions, vCorners.z ).xyz;
	vec3 bary = vBary;
	{
		vec3 e1 = p0 - p1, e2 = p2 - p0;
		vec3 c = p0 - mbEye;
		vec3 rc = cross( d, c );
		float det = dot( cross( e1, e2 ), d );
		if ( det != 0.0 ) {
			float invDet = 1.0 / det;
			float b1 = dot( rc, e2 ) * invDet, b2 = dot( rc, e1 ) * invDet;
			bary = vec3( 1.0 - b1 - b2, b1, b2 );
		}
	}
	vec3 position = p0 * bary.x + p1 * bary.y + p2 * bary.z;
	// The shading and geometric normals facing the camera, the mirror direction
	vec3 n = normalizeOr( mbFetchF( mbNormals, vCorners.x ).xyz * bary.x + mbFetchF( mbNormals, vCorners.y ).xyz * bary.y + mbFetchF( mbNormals, vCorners.z ).xyz * bary.z, vFaceNormal );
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
		// BakedMesh::blend_radiance: k = 1 groups share the exact r, read once. A corner whose
		// vertex never self-reflects, or whose cone leaves wo out, is the k = 1 group alone
		// (MirrorBakeShortcuts.js); so is one whose cell has four k = 1 corners
		float k1Weight = 0.0;
		radiance = vec3( 0.0 );
		for ( int i = 0; i < 3; i ++ ) {
			uint v = vCorners[ i ];
			float w = bary[ i ];
			if ( mbSurelyK1ByCone( v, - d ) ) {
				k1Weight += w;
				continue;
			}
			// The cell's bit: a continue here, not a return in mbLookup, because on SwiftShader an
			// early return saved nothing and a continue saves the rest of the loop's body where no
			// fragment of the SIMD group needs it
			uvec4 index;
			vec4 weight;
			uint cell;
			mbCell( mbToLocal( v, - d ), index, weight, cell );
			if ( mbCellShortcut( v, cell ) ) {
				k1Weight += w;
				continue;
			}
			MBLookup l = mbLookupInCell( v, index, weight, r );
			for ( int g = 0; g < 4; g ++ ) {
				if ( g >= l.len ) continue;
				if ( l.k[ g ] == 1u ) k1Weight += w * l.weight[ g ];
				else if ( l.k[ g ] != MB_TRAPPED ) radiance += ( w * l.weight[ g ] ) * mbLaterReflectance( l.k[ g ] ) * envObject( l.dir[ g ] );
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
			vec3 dir = bary.x * mbFetchF( mbVertexDirection, vCorners.x ).xyz + bary.y * mbFetchF( mbVertexDirection, vCorners.y ).xyz + bary.z * mbFetchF( mbVertexDirection, vCorners.z ).xyz;
			radiance = mbLaterReflectance( uint( a0.w ) ) * envObject( normalizeOr( dir, r ) );
		} else {
			radiance = bary.x * a0.rgb + bary.y * a1.rgb + bary.z * a2.rgb;
		}
	}

#elif defined( MB_HYBRID ) || defined( MB_RAYTRACE )
#if defined( MB_HYBRID ) && ! defined( MB_TRACE_PASS ) && defined( MB_DIRECTION_MASKS )
	// The conservative flag (hybrid.wgsl): r's cell in the direction mask of the side the view
	// ray arrives on, or r below the triangle. p0..p2 and r are in the object's space, the baked
	// mesh's, where the masks were made
	traced = mbMaskMayHit( vTriangle, backFacing ? 1u : 0u, p0, p1, p2, r );
#elif defined( MB_HYBRID ) && ! defined( MB_TRACE_PASS )
	// The table flag (a file without masks, or hybridFlag 'table'; it can miss): the back of a
	// triangle (no table), a mirror direction below the triangle itself (it hits the neighbours,
	// which no vertex table knows), or a corner of the view direction's cell with k ≠ 1 in any of
	// the three vertex tables
	traced = backFacing || dot( r, ng ) < 0.0;
	for ( int i = 0; i < 3; i ++ ) traced = traced || mbMaySelfReflect( vCorners[ i ], - d );
#else
	traced = true;
#endif
#ifdef MB_FLAG_PASS
	// Stencil path, first colour pass: flagged fragments are left to the trace pass, which the
	// stencil lets reach only them (MirrorBakeMaterial's hybrid passes)
	if ( traced ) discard;
	radiance = envObject( r );
#else
	// An if, not ?: (whose two sides a compiler may both evaluate): untraced fragments must not pay for the trace
	if ( traced ) radiance = mbTrace( position, ng, r );
	else radiance = envObject( r );
#endif
#endif

	// The first reflection's Fresnel term, exact at the fragment, in every mode
	radiance *= mbReflectance( abs( dot( d, n ) ) );
	mbColor = encodeOutput( radiance );
#ifdef MB_SHOW_TRACED
	// Debug view: traced samples tinted, for the traced-share readout
	mbColor = traced ? vec4( mbTracedTint, 1.0 ) : vec4( 0.0, 0.0, 0.0, 1.0 );
#endif
}
`;

/** The depth pre-pass of hybrid's stencil path: the object's depth, nothing else. */
export const depthFragmentShader = /* glsl */`
void main() {}
`;

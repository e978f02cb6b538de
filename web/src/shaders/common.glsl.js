/**
 * mirrorbake's conventions (SPEC "Conventions"), in GLSL ES 3.00: the equirectangular mapping
 * u = fract(atan2(x, −z) / 2π), v = acos(y) / π with the top row +Y, its rotation about +Y,
 * the tangent frame and the output transfer. Mirrors crates/mirrorbake-gpu/src/shaders/common.wgsl.
 *
 * Uniforms: envMap (equirectangular linear RGB, LinearFilter, repeat in u, clamp in v, no mips;
 * three's loaders, EXRLoader and HDRLoader alike, leave the image's top row at t = 1),
 * exposureScale (2^exposure). The environment's rotation about +Y is not here: each shader turns
 * its directions into the map's frame with one matrix uniform (the rotation folded in), which is
 * also what keeps SwiftShader from losing a vec2 uniform next to three-mesh-bvh's traversal loop.
 */
export const common = /* glsl */`
#define MB_PI 3.14159265358979
#define MB_TAU 6.28318530717959
#define MB_HALF_PI 1.57079632679490

uniform sampler2D envMap;
uniform float exposureScale;
uniform bool outputSRGB;

// glam's normalize_or: v / |v|, or the fallback when |v| is zero or not finite
vec3 normalizeOr( vec3 v, vec3 fallback ) {
	float len2 = dot( v, v );
	if ( len2 > 0.0 && len2 < 3.0e38 ) return v * inversesqrt( len2 );
	return fallback;
}

// atan(t) for t in [0, 1], Cephes atanf (|error| < 2e-7 rad): GLSL's atan and acos are loosely
// specified, enough to move the lookup's bilinear weights; these keep the GPU on the CPU's libm.
float atanUnit( float t ) {
	float x = t;
	float y = 0.0;
	if ( x > 0.41421356237 ) {
		y = 0.78539816339;
		x = ( x - 1.0 ) / ( x + 1.0 );
	}
	float z = x * x;
	return y + ( ( ( 8.05374449538e-2 * z - 1.38776856032e-1 ) * z + 1.99777106478e-1 ) * z - 3.33329491539e-1 ) * z * x + x;
}

// atan2(y, x) in (−π, π], atan2(0, 0) = 0
float atan2Precise( float y, float x ) {
	float ax = abs( x ), ay = abs( y );
	float hi = max( ax, ay );
	if ( hi == 0.0 ) return 0.0;
	float r = atanUnit( min( ax, ay ) / hi );
	if ( ay > ax ) r = MB_HALF_PI - r;
	if ( x < 0.0 ) r = MB_PI - r;
	if ( y < 0.0 ) r = - r;
	return r;
}

// acos through atan2: accurate near ±1, where acos is steep
float acosPrecise( float x ) {
	return atan2Precise( sqrt( max( ( 1.0 - x ) * ( 1.0 + x ), 0.0 ) ), x );
}

// The object's material (docs/metals.md; mirrorbake_core::material): columns η and k per RGB,
// and x of the third 1 for a conductor, 0 for the perfect mirror. A matrix, as mbObjectToEnv:
// SwiftShader loses vector uniforms next to three-mesh-bvh's traversal loop.
uniform mat3 mbMetal;

// fresnel_conductor: the full unpolarised conductor Fresnel reflectance of one channel (SPEC
// "Metals", Mitsuba 3's formula) at cos θ = c
float mbFresnelConductor( float cIn, float n, float k ) {
	float c = clamp( cIn, 0.0, 1.0 );
	float c2 = c * c, s2 = 1.0 - c2;
	float t = n * n - k * k - s2;
	float a2b2 = sqrt( t * t + 4.0 * n * n * k * k );
	float a = sqrt( max( ( a2b2 + t ) * 0.5, 0.0 ) );
	float rs = ( a2b2 + c2 - 2.0 * a * c ) / ( a2b2 + c2 + 2.0 * a * c );
	float acS2 = 2.0 * a * c * s2;
	float rp = rs * ( a2b2 * c2 + s2 * s2 - acS2 ) / ( a2b2 * c2 + s2 * s2 + acS2 );
	float f = 0.5 * ( rs + rp );
	return ( f == f && abs( f ) <= 1.0e30 ) ? f : 1.0;
}

// Material::reflectance at cos θ = |d · n|: 1 for the mirror
vec3 mbReflectance( float c ) {
	if ( mbMetal[ 2 ].x == 0.0 ) return vec3( 1.0 );
	return vec3( mbFresnelConductor( c, mbMetal[ 0 ].x, mbMetal[ 1 ].x ), mbFresnelConductor( c, mbMetal[ 0 ].y, mbMetal[ 1 ].y ), mbFresnelConductor( c, mbMetal[ 0 ].z, mbMetal[ 1 ].z ) );
}

// The table modes' reflections after the first of a k-bounce sample: F0^(k − 1)
vec3 mbLaterReflectance( uint k ) {
	if ( mbMetal[ 2 ].x == 0.0 || k <= 1u ) return vec3( 1.0 );
	return pow( mbReflectance( 1.0 ), vec3( float( k - 1u ) ) );
}

vec3 reflectDir( vec3 d, vec3 n ) {
	return d - 2.0 * dot( d, n ) * n;
}

vec2 dirToUv( vec3 d ) {
	float u = atan2Precise( d.x, - d.z ) / MB_TAU;
	if ( u < 0.0 ) u += 1.0;
	if ( u >= 1.0 ) u = 0.0;
	return vec2( u, acosPrecise( clamp( d.y, - 1.0, 1.0 ) ) / MB_PI );
}

vec3 uvToDir( vec2 uv ) {
	float phi = uv.x * MB_TAU;
	float theta = uv.y * MB_PI;
	float s = sin( theta );
	return vec3( s * sin( phi ), cos( theta ), - s * cos( phi ) );
}

// Radiance arriving from direction d of the map's own frame (EnvMap::radiance after to_map),
// bilinear at mip 0
vec3 envRadiance( vec3 d ) {
	vec2 uv = dirToUv( normalizeOr( d, vec3( 0.0, 1.0, 0.0 ) ) );
	return textureLod( envMap, vec2( uv.x, 1.0 - uv.y ), 0.0 ).rgb;
}

float srgbEncode( float c ) {
	return c <= 0.0031308 ? 12.92 * c : 1.055 * pow( c, 1.0 / 2.4 ) - 0.055;
}

// Linear radiance → the output: × 2^exposure, then (for an 8-bit canvas) clamped and sRGB-encoded
vec4 encodeOutput( vec3 radiance ) {
	vec3 c = radiance * exposureScale;
	if ( outputSRGB ) {
		c = clamp( c, 0.0, 1.0 );
		c = vec3( srgbEncode( c.r ), srgbEncode( c.g ), srgbEncode( c.b ) );
	}
	return vec4( c, 1.0 );
}
`;

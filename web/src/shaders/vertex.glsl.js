/**
 * Per-vertex data of the source mesh as RGBA32F textures, read by vertex index with texelFetch
 * (rows of TEXTURE_WIDTH texels, MirrorBakeMaterial.js), in GLSL ES 3.00:
 *
 *   mbPositions   vertex position
 *   mbNormals     vertex normal n, w = 1 where any sample of the vertex's table has k ≠ 1
 *   mbTangents    the bake's tangent t (TANGENT), w its bitangent sign: b = cross(n, t) · w
 */
export const vertex = /* glsl */`
uniform highp sampler2D mbPositions;
uniform highp sampler2D mbNormals;
uniform highp sampler2D mbTangents;

uint mbFetchU( highp usampler2D tex, uint i ) {
	uint w = uint( textureSize( tex, 0 ).x );
	return texelFetch( tex, ivec2( int( i % w ), int( i / w ) ), 0 ).r;
}

vec4 mbFetchF( highp sampler2D tex, uint i ) {
	uint w = uint( textureSize( tex, 0 ).x );
	return texelFetch( tex, ivec2( int( i % w ), int( i / w ) ), 0 );
}

// The vertex's frame (t, b, n) as the bake built it
void mbFrame( uint v, out vec3 t, out vec3 b, out vec3 n ) {
	n = mbFetchF( mbNormals, v ).xyz;
	vec4 tw = mbFetchF( mbTangents, v );
	t = tw.xyz;
	b = cross( n, t ) * tw.w;
}
`;

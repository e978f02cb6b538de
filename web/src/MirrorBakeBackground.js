import { BufferAttribute, BufferGeometry, GLSL3, Matrix3, Matrix4, Mesh, ShaderMaterial } from 'three';
import { envRotationInverse } from './MirrorBakeMaterial.js';
import { common } from './shaders/common.glsl.js';

const vertexShader = /* glsl */`
out vec2 vNdc;
void main() {
	vNdc = position.xy;
	gl_Position = vec4( position.xy, 1.0, 1.0 );
}
`;

const fragmentShader = /* glsl */`
precision highp float;
${common}
uniform mat4 mbInverseProjection;
uniform mat4 mbCameraWorld;
uniform mat3 mbWorldToEnv;
in vec2 vNdc;
layout( location = 0 ) out highp vec4 mbColor;
void main() {
	vec4 view = mbInverseProjection * vec4( vNdc, 1.0, 1.0 );
	vec3 d = normalize( ( mbCameraWorld * vec4( view.xyz / view.w, 0.0 ) ).xyz );
	mbColor = encodeOutput( envRadiance( mbWorldToEnv * d ) );
}
`;

/**
 * The environment behind everything, with mirrorbake's equirectangular convention and the same
 * exposure, rotation and output as MirrorBakeMaterial (three's `scene.background` maps
 * equirectangular images another way round). Add it to the scene; it draws first, at the far plane.
 */
export class MirrorBakeBackground extends Mesh {

	constructor( { envMap = null, exposure = 0, envRotation = 0 } = {} ) {

		const geometry = new BufferGeometry();
		geometry.setAttribute( 'position', new BufferAttribute( new Float32Array( [ - 1, - 1, 0, 3, - 1, 0, - 1, 3, 0 ] ), 3 ) );
		const material = new ShaderMaterial( {
			glslVersion: GLSL3, vertexShader, fragmentShader, depthWrite: false,
			uniforms: { envMap: { value: envMap }, mbWorldToEnv: { value: new Matrix3() }, exposureScale: { value: 1 }, outputSRGB: { value: true }, mbInverseProjection: { value: new Matrix4() }, mbCameraWorld: { value: new Matrix4() } },
		} );
		super( geometry, material );
		this.frustumCulled = false;
		this.renderOrder = - Infinity;
		this.exposure = exposure;
		this.envRotation = envRotation;
		this.isMirrorBakeBackground = true;

	}

	get envMap() {

		return this.material.uniforms.envMap.value;

	}

	set envMap( texture ) {

		this.material.uniforms.envMap.value = texture;

	}

	get outputSRGB() {

		return this.material.uniforms.outputSRGB.value;

	}

	set outputSRGB( value ) {

		this.material.uniforms.outputSRGB.value = value;

	}

	onBeforeRender( renderer, scene, camera ) {

		const u = this.material.uniforms;
		u.mbInverseProjection.value.copy( camera.projectionMatrixInverse );
		u.mbCameraWorld.value.copy( camera.matrixWorld );
		envRotationInverse( this.envRotation, u.mbWorldToEnv.value );
		u.exposureScale.value = 2 ** this.exposure;

	}

}

import { BufferAttribute, BufferGeometry, FloatType, GLSL3, Mesh, NearestFilter, OrthographicCamera, ShaderMaterial, Uniform, WebGLRenderTarget } from 'three';
import { vertexLookupVertexShader, vertexLookupFragmentShader } from './shaders/vertexLookup.glsl.js';

/**
 * table-vertex's per-vertex pass: once per frame, one fragment per vertex of the mesh runs the
 * paper's lookup for the direction toward the eye, into two float textures the mode's fragment
 * shader then reads by vertex index (see shaders/vertexLookup.glsl.js).
 */
export class VertexLookupPass {

	/** @param {import('./MirrorBakeMaterial.js').MirrorBakeMaterial} material whose uniforms (table, eye, environment) it shares */
	constructor( material ) {

		const positions = material.uniforms.mbPositions.value;
		const { width, height } = positions.image;
		this.target = new WebGLRenderTarget( width, height, { count: 2, type: FloatType, minFilter: NearestFilter, magFilter: NearestFilter, depthBuffer: false, generateMipmaps: false } );
		const uniforms = { mbVertexCount: new Uniform( material.sourceGeometry.attributes.position.count ) };
		for ( const name of [ 'envMap', 'exposureScale', 'outputSRGB', 'mbObjectToEnv', 'mbEye', 'mbMask', 'mbWordOffsets', 'mbEntries', 'mbK1Cells', 'mbK1Cones', 'mbNormals', 'mbTangents', 'mbPositions', 'mbMetal' ] ) uniforms[ name ] = material.uniforms[ name ];
		this.material = new ShaderMaterial( { glslVersion: GLSL3, vertexShader: vertexLookupVertexShader, fragmentShader: vertexLookupFragmentShader, uniforms, defines: material.defines, depthTest: false, depthWrite: false } );
		// One triangle covering the target
		const triangle = new BufferGeometry();
		triangle.setAttribute( 'position', new BufferAttribute( new Float32Array( [ - 1, - 1, 0, 3, - 1, 0, - 1, 3, 0 ] ), 3 ) );
		this.quad = new Mesh( triangle, this.material );
		this.quad.frustumCulled = false;
		this.camera = new OrthographicCamera();
		this.owner = material;

	}

	get radiance() {

		return this.target.textures[ 0 ];

	}

	get direction() {

		return this.target.textures[ 1 ];

	}

	render( renderer ) {

		if ( this.material.defines !== this.owner.defines ) {

			this.material.defines = this.owner.defines;
			this.material.needsUpdate = true;

		}

		const previous = renderer.getRenderTarget();
		const xr = renderer.xr.enabled;
		renderer.xr.enabled = false;
		renderer.setRenderTarget( this.target );
		renderer.render( this.quad, this.camera );
		renderer.setRenderTarget( previous );
		renderer.xr.enabled = xr;

	}

	dispose() {

		this.target.dispose();
		this.material.dispose();
		this.quad.geometry.dispose();

	}

}

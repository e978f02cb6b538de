import {
	ClampToEdgeWrapping, DataTexture, FloatType, GLSL3, LinearFilter, Matrix3, Matrix4, NearestFilter,
	RedIntegerFormat, RGBAFormat, ShaderMaterial, UnsignedIntType, Vector3, Vector4, RepeatWrapping,
	DoubleSide, BufferAttribute, WebGLRenderTarget, UnsignedByteType, Color, AlwaysStencilFunc, NotEqualStencilFunc,
	ReplaceStencilOp, KeepStencilOp, EqualDepth, LessEqualDepth,
} from 'three';
import { MeshBVH, MeshBVHUniformStruct } from 'three-mesh-bvh';
import { vertexShader, fragmentShader, depthFragmentShader } from './shaders/modes.glsl.js';
import { VertexLookupPass } from './VertexLookupPass.js';
import { resolveMetal } from './MirrorBakeMetals.js';
import { cellWordsPerVertex, k1CellBits, k1Cones } from './MirrorBakeShortcuts.js';

/** The rendering modes (SPEC "Modes every renderer offers"). */
export const MODES = Object.freeze( [ 'envmap', 'table-vertex', 'table-pixel', 'hybrid', 'raytrace' ] );
/** What decides which of hybrid's fragments are traced (`mirrorbake render --hybrid-flag`). */
const HYBRID_FLAGS = [ 'conservative', 'table' ];
const MODE_DEFINES = { 'envmap': 'MB_ENVMAP', 'table-vertex': 'MB_TABLE_VERTEX', 'table-pixel': 'MB_TABLE_PIXEL', 'hybrid': 'MB_HYBRID', 'raytrace': 'MB_RAYTRACE' };
/** K without a table (raytrace still works). */
const DEFAULT_MAX_BOUNCES = 8;
/** The bake's default secondary-ray offset, as a fraction of the bounding-box diagonal. */
const DEFAULT_OFFSET_SCALE = 1e-4;
/** The stencil bit hybrid's passes use (the rest of the stencil buffer is left alone). */
const STENCIL_BIT = 0x80;
/** Rows of the 1-D data textures: every WebGL2 implementation allows at least 4096. */
const TEXTURE_WIDTH = 4096;

/** A 1-D array as a 2-D texture of `TEXTURE_WIDTH` columns, read with texelFetch. */
function dataTexture( array, components, kind ) {

	const count = Math.max( 1, array.length / components );
	const width = Math.min( TEXTURE_WIDTH, count );
	const height = Math.ceil( count / width );
	const padded = new array.constructor( width * height * components );
	padded.set( array );
	const uint = kind === 'uint';
	const texture = new DataTexture( padded, width, height, uint ? RedIntegerFormat : RGBAFormat, uint ? UnsignedIntType : FloatType );
	if ( uint ) texture.internalFormat = 'R32UI';
	texture.minFilter = texture.magFilter = NearestFilter;
	texture.generateMipmaps = false;
	texture.needsUpdate = true;
	return texture;

}

/** Per-vertex vec3 data (and a fourth component) as RGBA32F texels. */
function vertexTexture( attribute, w ) {

	const count = attribute.count;
	const out = new Float32Array( 4 * count );
	for ( let i = 0; i < count; i ++ ) {

		out[ 4 * i ] = attribute.getX( i );
		out[ 4 * i + 1 ] = attribute.getY( i );
		out[ 4 * i + 2 ] = attribute.getZ( i );
		out[ 4 * i + 3 ] = typeof w === 'function' ? w( i ) : w;

	}

	return dataTexture( out, 4, 'float' );

}

/**
 * A mirror object's material: every mode of mirrorbake, reading the baked table of a
 * MIRRORBAKE_self_reflection glTF primitive (GLTFMirrorBakeExtension) and, for `hybrid` and
 * `raytrace`, tracing against the mesh's BVH (three-mesh-bvh) up to K reflections.
 *
 * The mesh must use `createMirrorBakeGeometry( geometry )` (or be a MirrorBakeMesh): each
 * fragment needs its triangle's three vertex indices and barycentrics. Environment maps follow
 * mirrorbake's equirectangular convention (u = atan2(x, −z) / 2π, top row +Y) in world space;
 * the object may be moved, rotated and uniformly scaled. The output is linear × 2^exposure,
 * clamped and sRGB-encoded (for the canvas); set `outputSRGB = false` to render linear
 * radiance into a float target. Renderer tone mapping is not applied.
 */
export class MirrorBakeMaterial extends ShaderMaterial {

	/**
	 * @param {object} parameters
	 * @param {import('three').BufferGeometry} parameters.geometry the indexed source geometry
	 *   (POSITION, NORMAL, TANGENT as exported): the tables' vertices
	 * @param {import('./MirrorBakeTable.js').MirrorBakeTable|null} [parameters.table] the baked table;
	 *   without one only `envmap` and `raytrace` render
	 * @param {import('three').Texture|null} [parameters.envMap] equirectangular environment
	 * @param {Error|null} [parameters.tableError] why the mesh's table could not be used (already
	 *   reported by whoever loaded it): the fallback to envmap then says so, without another warning
	 * @param {string} [parameters.mode] one of MODES; default `table-pixel` (`envmap` without a table)
	 * @param {number} [parameters.exposure] stops: the output is radiance × 2^exposure
	 * @param {number} [parameters.envRotation] degrees about +Y
	 * @param {string|{eta: number[], k: number[]}|null} [parameters.metal] the object's material:
	 *   null (the perfect mirror), a preset of METALS (`'gold'`, …) or `{ eta, k }` per RGB
	 * @param {string} [parameters.hybridFlag] `conservative` (default: the table's direction
	 *   masks where it has them, else its flag) or `table` (the table's flag, to compare)
	 */
	constructor( { geometry, table = null, tableError = null, envMap = null, mode, exposure = 0, envRotation = 0, metal = null, hybridFlag = 'conservative' } = {} ) {

		super( {
			glslVersion: GLSL3,
			vertexShader,
			fragmentShader,
			side: DoubleSide,
			uniforms: {
				envMap: { value: null },
				exposureScale: { value: 1 },
				outputSRGB: { value: true },
				mbObjectToEnv: { value: new Matrix3() },
				mbEye: { value: new Vector3() },
				mbRayForward: { value: new Vector3() },
				mbRayRight: { value: new Vector3() },
				mbRayUp: { value: new Vector3() },
				mbViewport: { value: new Vector4() },
				mbExactRays: { value: false },
				mbMask: { value: null },
				mbWordOffsets: { value: null },
				mbEntries: { value: null },
				mbK1Cells: { value: null },
				mbK1Cones: { value: null },
				mbMaskIndex: { value: null },
				mbMaskWords: { value: null },
				mbNormals: { value: null },
				mbTangents: { value: null },
				mbPositions: { value: null },
				mbBVHIndex: { value: null },
				mbBVHPosition: { value: null },
				mbBVHBounds: { value: null },
				mbBVHContents: { value: null },
				mbOffset: { value: 0 },
				mbVertexRadiance: { value: null },
				mbVertexDirection: { value: null },
				mbTracedTint: { value: new Color( 1, 0, 0 ) },
				mbMetal: { value: new Matrix3().set( 0, 0, 0, 0, 0, 0, 0, 0, 0 ) },
			},
		} );
		if ( ! geometry?.attributes?.position || ! geometry.attributes.normal ) throw new Error( 'MirrorBakeMaterial: the geometry needs position and normal attributes' );

		this.isMirrorBakeMaterial = true;
		this.type = 'MirrorBakeMaterial';
		this.table = table;
		this.sourceGeometry = geometry;
		/** Set when the requested mode could not be served (no table, or a flag-only one): why. */
		this.fallbackReason = null;
		this.exposure = exposure;
		this.envRotation = envRotation;
		this.envMap = envMap;
		this._bvh = null;
		this._vertexPass = null;
		/**
		 * hybrid in three passes where the render target has a stencil buffer (create the
		 * WebGLRenderer with `stencil: true`): depth, then the untraced fragments (marking them in
		 * the stencil), then the trace, which the stencil test lets reach the flagged fragments
		 * only; elsewhere one pass, in which a GPU pays for the trace per warp or SIMD group that
		 * has a flagged fragment (SwiftShader: per draw). Same image either way.
		 */
		this.hybridStencil = true;
		this._passes = null;
		this._stencilPath = false;
		this.tableError = tableError;
		this.metal = metal;
		this._warned = new Set();
		this._lookupShortcuts = true;
		this._setupVertexData();
		this._hybridFlag = 'conservative';
		this.hybridFlag = hybridFlag;
		this.mode = mode ?? ( table && ! table.flagOnly ? 'table-pixel' : 'envmap' );

	}

	/** The equirectangular environment (linear RGB). Its sampler is set to mirrorbake's: bilinear, repeat in u, clamp in v, no mips. */
	get envMap() {

		return this.uniforms.envMap.value;

	}

	set envMap( texture ) {

		if ( texture ) {

			texture.wrapS = RepeatWrapping;
			texture.wrapT = ClampToEdgeWrapping;
			texture.minFilter = texture.magFilter = LinearFilter;
			texture.generateMipmaps = false;
			texture.needsUpdate = true;

		}

		this.uniforms.envMap.value = texture;

	}

	/** Whether the output is clamped and sRGB-encoded (an 8-bit canvas) or linear (a float target). */
	get outputSRGB() {

		return this.uniforms.outputSRGB.value;

	}

	set outputSRGB( value ) {

		this.uniforms.outputSRGB.value = value;

	}

	/**
	 * The object's material: null for the perfect mirror (reflectance 1), else `{ eta, k }` per
	 * RGB, whose conductor Fresnel term multiplies every reflection (docs/metals.md). Set a preset
	 * name (`'gold'`, `'copper'`, …; see METALS) or `{ eta, k }`; it changes live, no rebake.
	 */
	get metal() {

		return this._metal;

	}

	set metal( metal ) {

		this._metal = resolveMetal( metal );
		const m = this._metal;
		// Column-major: columns η, k and (1 for a conductor, 0, 0), as common.glsl.js reads them
		this.uniforms.mbMetal.value.fromArray( m ? [ ...m.eta, ...m.k, 1, 0, 0 ] : [ 0, 0, 0, 0, 0, 0, 0, 0, 0 ] );

	}

	/** K: the reflections counted on the object (the table's, else 8). */
	get maxBounces() {

		return this.table ? this.table.maxBounces : DEFAULT_MAX_BOUNCES;

	}

	/**
	 * What decides which of hybrid's fragments are ray traced: `conservative` (the default) uses
	 * the table's direction masks, which never miss a self-reflection (the image is raytrace's),
	 * and the table's flag when the file has no masks; `table` always uses the table's flag
	 * (round one's, which can miss; kept to compare). `effectiveHybridFlag` says which is used.
	 */
	get hybridFlag() {

		return this._hybridFlag;

	}

	set hybridFlag( flag ) {

		if ( ! HYBRID_FLAGS.includes( flag ) ) throw new Error( `MirrorBakeMaterial: unknown hybridFlag '${flag}'; expected one of ${HYBRID_FLAGS.join( ', ' )}` );
		if ( flag === this._hybridFlag ) return;
		this._hybridFlag = flag;
		if ( this._mode !== undefined ) this._updateDefines();

	}

	/** The flag hybrid uses: `conservative` where the table has direction masks and hybridFlag allows them, else `table`; null without a table. */
	get effectiveHybridFlag() {

		if ( ! this.table ) return null;
		return this._hybridFlag === 'conservative' && this.table.directionMasks ? 'conservative' : 'table';

	}

	/**
	 * Whether `table-pixel` and `table-vertex` take their shortcuts past the lookup where a
	 * corner's cell is surely all k = 1 (a cone per vertex, then the cell's bit:
	 * MirrorBakeShortcuts.js): the same image, fewer table fetches. Off, every corner takes the
	 * full lookup; kept to compare.
	 */
	get lookupShortcuts() {

		return this._lookupShortcuts;

	}

	set lookupShortcuts( on ) {

		if ( on === this._lookupShortcuts ) return;
		this._lookupShortcuts = on;
		if ( this._mode !== undefined ) this._updateDefines();

	}

	/** The requested mode; `effectiveMode` is what renders. */
	get mode() {

		return this._mode;

	}

	set mode( mode ) {

		if ( ! MODES.includes( mode ) ) throw new Error( `MirrorBakeMaterial: unknown mode '${mode}'; expected one of ${MODES.join( ', ' )}` );
		this._mode = mode;
		let effective = mode;
		this.fallbackReason = null;
		if ( ( mode === 'table-vertex' || mode === 'table-pixel' || mode === 'hybrid' ) && ! this.table ) {

			effective = 'envmap';
			this.fallbackReason = this.tableError ? `mode ${mode} needs a baked table: ${this.tableError.message}` : `mode ${mode} needs a baked table, and this mesh has none`;

		} else if ( ( mode === 'table-vertex' || mode === 'table-pixel' ) && this.table.flagOnly ) {

			effective = 'envmap';
			this.fallbackReason = `mode ${mode} needs exit directions, but this is a flag-only table (it can only drive hybrid)`;

		}

		if ( this.fallbackReason && ! this.tableError && ! this._warned.has( mode ) ) {

			this._warned.add( mode );
			console.warn( `MirrorBakeMaterial: ${this.fallbackReason}; rendering envmap` );

		}

		if ( effective === 'hybrid' || effective === 'raytrace' ) this._ensureBVH();
		this.effectiveMode = effective;
		this._updateDefines();

	}

	_updateDefines() {

		const t = this.table;
		const defines = {
			MB_WORDS: t ? t.wordsPerVertex : 1,
			MB_CELL_WORDS: t ? cellWordsPerVertex( t ) : 1,
			MB_AZIMUTHS: t ? t.sampleAzimuths : 16,
			MB_RINGS: t ? t.sampleRings : 16,
			MB_EXIT_AZIMUTHS: t ? t.exitAzimuths : 256,
			MB_EXIT_RINGS: t ? t.exitRings : 127,
			MB_MAX_BOUNCES: this.maxBounces,
			[ MODE_DEFINES[ this.effectiveMode ] ]: '',
		};
		if ( t?.flagOnly ) defines.MB_FLAG_ONLY = '';
		if ( ! this._lookupShortcuts ) defines.MB_NO_LOOKUP_SHORTCUTS = '';
		if ( this.effectiveMode === 'hybrid' && this.effectiveHybridFlag === 'conservative' ) defines.MB_DIRECTION_MASKS = '';
		if ( this._showTraced ) defines.MB_SHOW_TRACED = '';
		else if ( this._stencilPath ) defines.MB_FLAG_PASS = '';
		this.defines = defines;
		this.needsUpdate = true;

	}

	/** Textures of the vertex data and the table, built once. */
	_setupVertexData() {

		const g = this.sourceGeometry;
		const t = this.table;
		const u = this.uniforms;
		const selfReflects = t ? ( i ) => t.vertexSelfReflects[ i ] : 0;
		u.mbNormals.value = vertexTexture( g.attributes.normal, selfReflects );
		u.mbPositions.value = vertexTexture( g.attributes.position, 1 );
		const tangent = g.attributes.tangent;
		u.mbTangents.value = tangent ? vertexTexture( tangent, ( i ) => tangent.getW( i ) ) : vertexTexture( g.attributes.normal, 1 );
		if ( t && ! tangent ) throw new Error( 'MirrorBakeMaterial: the geometry has no TANGENT: the bake\'s frames travel there' );
		u.mbMask.value = dataTexture( t ? t.mask : new Uint32Array( 1 ), 1, 'uint' );
		u.mbWordOffsets.value = dataTexture( t ? t.wordOffsets : new Uint32Array( 1 ), 1, 'uint' );
		u.mbEntries.value = dataTexture( t && t.entries.length ? t.entries : new Uint32Array( 1 ), 1, 'uint' );
		// table-pixel's shortcuts (MirrorBakeShortcuts.js): the cells' bits, and the cones in the
		// frames the shaders build (mbFrame)
		const cellBits = t ? k1CellBits( t ) : new Uint32Array( 1 );
		u.mbK1Cells.value = dataTexture( cellBits, 1, 'uint' );
		const components = ( attribute, size ) => Float32Array.from( { length: size * attribute.count }, ( _, i ) => attribute.getComponent( Math.floor( i / size ), i % size ) );
		const cones = t ? k1Cones( t, cellBits, components( g.attributes.normal, 3 ), components( tangent, 4 ) ) : new Float32Array( 4 );
		u.mbK1Cones.value = dataTexture( cones, 4, 'float' );
		const masks = t?.directionMasks;
		u.mbMaskIndex.value = dataTexture( masks ? masks.index : new Uint32Array( 1 ), 1, 'uint' );
		u.mbMaskWords.value = dataTexture( masks ? masks.words : new Uint32Array( 1 ), 1, 'uint' );
		g.computeBoundingBox();
		const extent = g.boundingBox.getSize( new Vector3() ).length();
		u.mbOffset.value = ( t ? t.offsetScale : DEFAULT_OFFSET_SCALE ) * extent;

	}

	/** hybrid's and raytrace's BVH over the source triangles (three-mesh-bvh), built on first use. */
	_ensureBVH() {

		if ( this._bvh ) return;
		// MeshBVH reorders the index it is given: build it on a copy, the vertices stay shared
		const g = this.sourceGeometry;
		const copy = g.clone();
		if ( ! copy.index ) copy.setIndex( new BufferAttribute( Uint32Array.from( { length: copy.attributes.position.count }, ( _, i ) => i ), 1 ) );
		this._bvh = new MeshBVH( copy, { maxLeafSize: 4 } );
		const packed = new MeshBVHUniformStruct();
		packed.updateFrom( this._bvh );
		this._bvhTextures = packed;
		this.uniforms.mbBVHIndex.value = packed.index;
		this.uniforms.mbBVHPosition.value = packed.position;
		this.uniforms.mbBVHBounds.value = packed.bvhBounds;
		this.uniforms.mbBVHContents.value = packed.bvhContents;

	}

	/** Per-frame uniforms: the eye and the environment's frame in the object's space. */
	onBeforeRender( renderer, scene, camera, geometry, object ) {

		const inverse = _matrix.copy( object.matrixWorld ).invert();
		this.uniforms.mbEye.value.setFromMatrixPosition( camera.matrixWorld ).applyMatrix4( inverse );
		// The rotation part of matrixWorld, scale removed: directions of the object's space → world
		const m = _matrix.copy( object.matrixWorld );
		const sx = _v.setFromMatrixColumn( m, 0 ).length(), sy = _v.setFromMatrixColumn( m, 1 ).length(), sz = _v.setFromMatrixColumn( m, 2 ).length();
		m.scale( _v.set( 1 / sx, 1 / sy, 1 / sz ) );
		const objectToWorld = _m3b.setFromMatrix4( m );
		this.uniforms.mbObjectToEnv.value.copy( objectToWorld ).premultiply( envRotationInverse( this.envRotation, _m3 ) );
		this._updateCameraRays( renderer, camera, objectToWorld.transpose() );
		this.uniforms.exposureScale.value = 2 ** this.exposure;
		this._setStencilPath( this.effectiveMode === 'hybrid' && this.hybridStencil && ! this._showTraced && hasStencil( renderer ) );
		if ( this._stencilPath ) {

			// Pass 1 of 3: the object's depth, clearing our stencil bit where it covers
			const passes = this._hybridPasses();
			renderer.renderBufferDirect( camera, scene, geometry, passes.depth, object, null );

		}

		if ( this.effectiveMode === 'table-vertex' ) {

			this._vertexPass ??= new VertexLookupPass( this );
			this._vertexPass.render( renderer );
			this.uniforms.mbVertexRadiance.value = this._vertexPass.radiance;
			this.uniforms.mbVertexDirection.value = this._vertexPass.direction;

		}

	}

	/** Called by the mesh after its draw (applyMirrorBake sets `onAfterRender`): hybrid's trace pass. */
	afterDraw( renderer, scene, camera, geometry, object ) {

		if ( ! this._stencilPath ) return;
		// Pass 3 of 3: the trace, where the stencil says the untraced pass left the fragment
		renderer.renderBufferDirect( camera, scene, geometry, this._hybridPasses().trace, object, null );

	}

	/** Switches this material between hybrid's one pass and its stencil passes (pass 2 of 3). */
	_setStencilPath( on ) {

		if ( on === this._stencilPath ) return;
		this._stencilPath = on;
		this.stencilWrite = on;
		this.stencilFunc = AlwaysStencilFunc;
		this.stencilRef = STENCIL_BIT;
		this.stencilWriteMask = STENCIL_BIT;
		this.stencilZPass = ReplaceStencilOp;
		this.depthFunc = on ? EqualDepth : LessEqualDepth;
		this.depthWrite = ! on;
		this._updateDefines();

	}

	/** The depth pre-pass and the trace pass of hybrid's stencil path, sharing this material's uniforms. */
	_hybridPasses() {

		// Cached by defines, not rebuilt on every mode change: the demo's split view switches
		// modes twice a frame, and disposing a pass would release its compiled program
		const defines = { ...this.defines, MB_TRACE_PASS: '' };
		// The trace pass traces what the stencil lets through: no flag, whichever it is
		delete defines.MB_FLAG_PASS;
		delete defines.MB_DIRECTION_MASKS;
		const key = JSON.stringify( defines );
		this._passes ??= new Map();
		if ( this._passes.has( key ) ) return this._passes.get( key );
		const common = { glslVersion: GLSL3, vertexShader, side: DoubleSide, stencilWrite: true, stencilFuncMask: STENCIL_BIT };
		const depth = new ShaderMaterial( { ...common, fragmentShader: depthFragmentShader, colorWrite: false, stencilRef: 0, stencilWriteMask: STENCIL_BIT, stencilFunc: AlwaysStencilFunc, stencilZPass: ReplaceStencilOp } );
		const trace = new ShaderMaterial( { ...common, fragmentShader, uniforms: this.uniforms, defines, depthFunc: EqualDepth, depthWrite: false, stencilRef: STENCIL_BIT, stencilWriteMask: 0, stencilFunc: NotEqualStencilFunc, stencilFail: KeepStencilOp, stencilZFail: KeepStencilOp, stencilZPass: KeepStencilOp } );
		const passes = { depth, trace };
		this._passes.set( key, passes );
		return passes;

	}

	/**
	 * The camera rays of mirrorbake's pinhole camera (CameraRays: pixel centres through
	 * forward + sx · right + sy · up), in the object's space, for a PerspectiveCamera without a
	 * view offset or zoom; other cameras use the interpolated position instead.
	 */
	_updateCameraRays( renderer, camera, worldToObject ) {

		const u = this.uniforms;
		u.mbExactRays.value = camera.isPerspectiveCamera === true && camera.zoom === 1 && ! camera.view?.enabled && ! camera.filmOffset && ! renderer.xr?.isPresenting;
		if ( ! u.mbExactRays.value ) return;
		renderer.getCurrentViewport( u.mbViewport.value );
		const tanHalf = Math.tan( camera.fov * Math.PI / 360 );
		const e = camera.matrixWorld.elements;
		u.mbRayRight.value.set( e[ 0 ], e[ 1 ], e[ 2 ] ).normalize().multiplyScalar( tanHalf * camera.aspect ).applyMatrix3( worldToObject );
		u.mbRayUp.value.set( e[ 4 ], e[ 5 ], e[ 6 ] ).normalize().multiplyScalar( tanHalf ).applyMatrix3( worldToObject );
		u.mbRayForward.value.set( - e[ 8 ], - e[ 9 ], - e[ 10 ] ).normalize().applyMatrix3( worldToObject );

	}

	/**
	 * The share of the object's pixels that `hybrid` ray traces for this camera: renders the
	 * object alone into a `width` × `height` target with traced fragments marked, and counts.
	 * @returns {{objectPixels: number, tracedPixels: number, share: number}}
	 */
	measureTracedShare( renderer, object, camera, width = 256, height = 256 ) {

		const target = new WebGLRenderTarget( width, height, { type: UnsignedByteType } );
		const previous = { target: renderer.getRenderTarget(), autoClear: renderer.autoClear, clear: renderer.getClearColor( new Color() ), alpha: renderer.getClearAlpha() };
		this._showTraced = true;
		this._updateDefines();
		try {

			renderer.setRenderTarget( target );
			renderer.setClearColor( 0x000000, 0 );
			renderer.clear();
			renderer.render( object, camera );

			const pixels = new Uint8Array( 4 * width * height );
			renderer.readRenderTargetPixels( target, 0, 0, width, height, pixels );
			let objectPixels = 0, tracedPixels = 0;
			for ( let i = 0; i < pixels.length; i += 4 ) {

				if ( pixels[ i + 3 ] > 127 ) {

					objectPixels ++;
					if ( pixels[ i ] > 127 ) tracedPixels ++;

				}

			}

			return { objectPixels, tracedPixels, share: tracedPixels / Math.max( 1, objectPixels ) };

		} finally {

			this._showTraced = false;
			this._updateDefines();
			renderer.setRenderTarget( previous.target );
			renderer.setClearColor( previous.clear, previous.alpha );
			target.dispose();

		}

	}

	dispose() {

		const u = this.uniforms;
		for ( const name of [ 'mbMask', 'mbWordOffsets', 'mbEntries', 'mbK1Cells', 'mbK1Cones', 'mbMaskIndex', 'mbMaskWords', 'mbNormals', 'mbTangents', 'mbPositions' ] ) u[ name ].value?.dispose();
		this._bvhTextures?.dispose();
		this._vertexPass?.dispose();
		for ( const { depth, trace } of this._passes?.values() ?? [] ) {

			depth.dispose();
			trace.dispose();

		}

		super.dispose();

	}

}

/** Whether what the renderer draws into now has a stencil buffer. */
function hasStencil( renderer ) {

	const target = renderer.getRenderTarget();
	return target ? target.stencilBuffer === true : renderer.getContext().getContextAttributes()?.stencil === true;

}

/**
 * World directions → the environment map's frame: the inverse rotation about +Y by `degrees`
 * (EnvMap::to_map: (c x − s z, y, s x + c z)).
 */
export function envRotationInverse( degrees, target = new Matrix3() ) {

	const a = degrees * Math.PI / 180, c = Math.cos( a ), s = Math.sin( a );
	return target.set( c, 0, - s, 0, 1, 0, s, 0, c );

}

const _m3 = new Matrix3();
const _m3b = new Matrix3();
const _matrix = new Matrix4();
const _v = new Vector3();

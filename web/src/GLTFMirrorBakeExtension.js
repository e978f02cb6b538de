import { EXTENSION_NAME, MirrorBakeTable } from './MirrorBakeTable.js';
import { applyMirrorBake } from './MirrorBakeMesh.js';

/**
 * GLTFLoader plugin for MIRRORBAKE_self_reflection: every mesh primitive that carries the
 * extension becomes a mirror object with a MirrorBakeMaterial reading its baked table.
 *
 *     const loader = new GLTFLoader().register( ( parser ) => new GLTFMirrorBakeExtension( parser, { envMap } ) );
 *
 * A primitive whose extension cannot be used (truncated, another version, a mesh that is not the
 * one it was baked from) still becomes a mirror object, rendered as `envmap`, and the plugin
 * warns once per file on the console; it never throws for it. Primitives without the extension
 * are left as they are.
 */
export class GLTFMirrorBakeExtension {

	/**
	 * @param {import('three/addons/loaders/GLTFLoader.js').GLTFParser} parser
	 * @param {object} [options] MirrorBakeMaterial parameters for every baked mesh (envMap, mode, exposure, envRotation)
	 */
	constructor( parser, options = {} ) {

		this.name = EXTENSION_NAME;
		this.parser = parser;
		this.options = options;
		/** Why each unusable table was refused, in file order. */
		this.errors = [];

	}

	async afterRoot( result ) {

		const json = this.parser.json;
		const meshes = [];
		for ( const scene of result.scenes ) scene.traverse( ( o ) => o.isMesh && meshes.push( o ) );
		for ( const mesh of meshes ) {

			const mapping = this.parser.associations.get( mesh );
			if ( mapping?.meshes === undefined || mapping.primitives === undefined ) continue;
			const primitive = json.meshes?.[ mapping.meshes ]?.primitives?.[ mapping.primitives ];
			const ext = primitive?.extensions?.[ EXTENSION_NAME ];
			if ( ! ext ) continue;
			let table = null;
			try {

				table = await this._loadTable( ext, mesh.geometry );

			} catch ( error ) {

				this.errors.push( error );
				if ( this.errors.length === 1 ) console.warn( `GLTFMirrorBakeExtension: ${error.message}; rendering envmap` );

			}

			const error = table ? null : this.errors.at( - 1 );
			const material = applyMirrorBake( mesh, table, table ? this.options : { ...this.options, mode: 'envmap', tableError: error } );
			mesh.userData.mirrorbake = { table, error };
			material.name = `${mesh.name || 'mesh'} (mirrorbake)`;

		}

	}

	async _loadTable( ext, geometry ) {

		const view = ( index ) => Number.isInteger( index ) ? this.parser.getDependency( 'bufferView', index ) : Promise.resolve( undefined );
		const masks = ext.directionMasks;
		const [ mask, wordOffsets, entries, index, words ] = await Promise.all( [ view( ext.mask ), view( ext.wordOffsets ), view( ext.entries ), view( masks?.index ), view( masks?.words ) ] );
		const attr = ( name ) => geometry.attributes[ name ]?.array;
		return new MirrorBakeTable( ext, { mask, wordOffsets, entries, directionMasks: { index, words } }, { position: attr( 'position' ), normal: attr( 'normal' ), tangent: attr( 'tangent' ), index: geometry.index?.array } );

	}

}

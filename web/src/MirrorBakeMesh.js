import { Mesh } from 'three';
import { createMirrorBakeGeometry } from './MirrorBakeGeometry.js';
import { MirrorBakeMaterial } from './MirrorBakeMaterial.js';

/**
 * A mirror object with its baked self-reflection table: `geometry` (indexed, with the exported
 * NORMAL and TANGENT) drawn with a MirrorBakeMaterial. GLTFMirrorBakeExtension sets loaded
 * meshes up the same way, in place (see `applyMirrorBake`).
 */
export class MirrorBakeMesh extends Mesh {

	/**
	 * @param {import('three').BufferGeometry} geometry
	 * @param {import('./MirrorBakeTable.js').MirrorBakeTable|null} table
	 * @param {object} [parameters] MirrorBakeMaterial's parameters (envMap, mode, exposure, envRotation, metal)
	 */
	constructor( geometry, table, parameters = {} ) {

		super( createMirrorBakeGeometry( geometry ), new MirrorBakeMaterial( { ...parameters, geometry, table } ) );
		this.isMirrorBakeMesh = true;
		this.onAfterRender = afterRender;

	}

}

/**
 * Turns an existing mesh (a glTF primitive) into a mirror object in place: its geometry becomes
 * the expanded one, its material a MirrorBakeMaterial over the original geometry and `table`.
 * @returns {MirrorBakeMaterial}
 */
export function applyMirrorBake( mesh, table, parameters = {} ) {

	const source = mesh.geometry;
	const material = new MirrorBakeMaterial( { ...parameters, geometry: source, table } );
	mesh.geometry = createMirrorBakeGeometry( source );
	mesh.material = material;
	mesh.onAfterRender = afterRender;
	return material;

}

/** A mirror object's onAfterRender: the material's last pass (hybrid's trace, when it draws in passes). */
function afterRender( renderer, scene, camera, geometry, material ) {

	if ( material?.isMirrorBakeMaterial ) material.afterDraw( renderer, scene, camera, geometry, this );

}

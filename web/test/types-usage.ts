// Compiled with `tsc --noEmit` by test/types.test.mjs: the README's usage, typed.
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { GLTFMirrorBakeExtension, MirrorBakeBackground, MirrorBakeMaterial, MirrorBakeMode, MirrorBakeHybridFlag, MODES } from 'mirrorbake-three';

export async function show( renderer: THREE.WebGLRenderer, envMap: THREE.Texture ): Promise<number> {

	const loader = new GLTFLoader().register( ( parser ) => new GLTFMirrorBakeExtension( parser, { envMap, mode: 'hybrid' } ) );
	const gltf = await loader.loadAsync( 'teapot.glb' );
	const scene = new THREE.Scene();
	scene.add( new MirrorBakeBackground( { envMap } ), gltf.scene );
	const camera = new THREE.PerspectiveCamera( 35, 1, 0.01, 100 );
	let share = 0;
	gltf.scene.traverse( ( o ) => {

		if ( o instanceof THREE.Mesh && o.material instanceof MirrorBakeMaterial ) {

			const mode: MirrorBakeMode = MODES[ 2 ];
			o.material.mode = mode;
			o.material.exposure = 0.5;
			o.material.metal = 'gold';
			const gold = o.material.metal;
			if ( gold ) o.material.metal = { eta: gold.eta, k: [ 3, 2, 1 ] };
			const masks = o.material.table?.directionMasks;
			const flag: MirrorBakeHybridFlag = masks && masks.entries > 2 ? 'conservative' : 'table';
			o.material.hybridFlag = flag;
			if ( o.material.effectiveHybridFlag !== flag ) throw new Error( 'unexpected hybrid flag' );
			share = o.material.measureTracedShare( renderer, o, camera ).share;

		}

	} );
	renderer.render( scene, camera );
	return share;

}

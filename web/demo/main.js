// The demo page: orbit / zoom / pan, every mode, the built-in environments or a dropped one,
// a dropped GLB, a split view against envmap, and frame time and traced share on screen.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { EXRLoader } from 'three/addons/loaders/EXRLoader.js';
import { HDRLoader } from 'three/addons/loaders/HDRLoader.js';
import GUI from 'three/addons/libs/lil-gui.module.min.js';
import { GLTFMirrorBakeExtension, MirrorBakeBackground, MODES, applyMirrorBake } from 'mirrorbake-three';

const canvas = document.getElementById( 'view' );
const hud = document.getElementById( 'hud' );
const splitLine = document.getElementById( 'split' );
const labels = document.getElementById( 'labels' );
const params = new URLSearchParams( location.search );

// A stencil buffer lets hybrid trace only the flagged fragments (MirrorBakeMaterial.hybridStencil)
const renderer = new THREE.WebGLRenderer( { canvas, antialias: false, stencil: true } );
renderer.setPixelRatio( Math.min( window.devicePixelRatio, 2 ) );
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera( 35, 1, 0.01, 1000 );
const controls = new OrbitControls( camera, canvas );
controls.enableDamping = true;
const background = new MirrorBakeBackground();
scene.add( background );

const state = {
	mode: params.get( 'mode' ) ?? 'table-pixel',
	environment: params.get( 'env' ) ?? 'city',
	split: params.has( 'split' ),
	exposure: 0,
	envRotation: 0,
	object: params.get( 'glb' ) ?? 'teapot',
};
const environments = { city: 'assets/city.exr', studio: 'assets/studio.exr' };
const objects = { teapot: 'assets/teapot.glb', bunny: 'assets/bunny.glb' };
let model = null;
let materials = [];
let envMap = null;
let status = '';

// --- loading -------------------------------------------------------------------------------

async function loadEnvironment( url, name = url ) {

	const loader = /\.hdr$/i.test( name ) ? new HDRLoader() : new EXRLoader();
	const texture = await loader.loadAsync( url );
	envMap?.dispose();
	envMap = texture;
	background.envMap = texture;
	for ( const m of materials ) m.envMap = texture;

}

async function loadModel( url, name = url ) {

	const start = performance.now();
	const extensions = [];
	const loader = new GLTFLoader().register( ( parser ) => {

		const ext = new GLTFMirrorBakeExtension( parser, { envMap, mode: state.mode } );
		extensions.push( ext );
		return ext;

	} );
	const gltf = await loader.loadAsync( url );
	if ( model ) {

		scene.remove( model );
		for ( const m of materials ) m.dispose();

	}

	model = gltf.scene;
	materials = [];
	let plain = 0;
	model.traverse( ( o ) => {

		if ( ! o.isMesh ) return;
		// Meshes without a baked table become mirrors too: envmap and raytrace need none
		if ( ! o.material.isMirrorBakeMaterial ) {

			applyMirrorBake( o, null, { envMap, mode: 'envmap' } );
			plain ++;

		}

		materials.push( o.material );

	} );
	scene.add( model );
	frame( model );
	setMode( state.mode );
	const errors = extensions.flatMap( ( e ) => e.errors.map( ( x ) => x.message ) );
	status = `${name}: ${materials.length - plain} baked mesh(es)${plain ? `, ${plain} without a table (envmap, raytrace)` : ''}${errors.length ? `; ${errors[ 0 ]}` : ''}`;
	firstFrame = { start, done: false };

}

function frame( object ) {

	const sphere = new THREE.Box3().setFromObject( object ).getBoundingSphere( new THREE.Sphere() );
	const distance = sphere.radius / Math.sin( THREE.MathUtils.degToRad( camera.fov / 2 ) ) * 0.8;
	const dir = new THREE.Vector3( 2.6, 1.6, 4.2 ).normalize();
	camera.position.copy( sphere.center ).addScaledVector( dir, distance );
	camera.near = distance / 100;
	camera.far = distance * 100;
	camera.updateProjectionMatrix();
	controls.target.copy( sphere.center );
	controls.update();

}

function setMode( mode ) {

	state.mode = mode;
	for ( const m of materials ) m.mode = mode;

}

// --- controls ------------------------------------------------------------------------------

const gui = new GUI( { title: 'mirrorbake' } );
gui.add( state, 'object', Object.keys( objects ) ).name( 'object' ).onChange( ( v ) => loadModel( objects[ v ], v ).catch( fail ) );
gui.add( state, 'mode', MODES ).onChange( setMode );
gui.add( state, 'environment', Object.keys( environments ) ).onChange( ( v ) => loadEnvironment( environments[ v ], v ).catch( fail ) );
gui.add( state, 'split' ).name( 'split vs envmap' );
gui.add( state, 'exposure', - 4, 4, 0.1 );
gui.add( state, 'envRotation', 0, 360, 1 ).name( 'env rotation °' );

for ( const type of [ 'dragenter', 'dragover' ] ) window.addEventListener( type, ( e ) => {

	e.preventDefault();
	document.body.classList.add( 'dragging' );

} );
window.addEventListener( 'dragleave', () => document.body.classList.remove( 'dragging' ) );
window.addEventListener( 'drop', ( e ) => {

	e.preventDefault();
	document.body.classList.remove( 'dragging' );
	for ( const file of e.dataTransfer.files ) {

		const url = URL.createObjectURL( file );
		if ( /\.(glb|gltf)$/i.test( file.name ) ) loadModel( url, file.name ).catch( fail );
		else if ( /\.(hdr|exr)$/i.test( file.name ) ) loadEnvironment( url, file.name ).then( () => {

			status = `environment ${file.name}`;

		} ).catch( fail );
		else fail( new Error( `${file.name}: drop a .glb, .hdr or .exr` ) );

	}

} );

function fail( error ) {

	console.error( error );
	status = `error: ${error.message}`;

}

// --- the frame loop ------------------------------------------------------------------------

let firstFrame = null;
let lastTime = performance.now();
const frameTimes = [];
let traced = null;
let frameCount = 0;

function render() {

	const now = performance.now();
	frameTimes.push( now - lastTime );
	if ( frameTimes.length > 60 ) frameTimes.shift();
	lastTime = now;
	controls.update();
	const width = canvas.clientWidth, height = canvas.clientHeight;
	if ( canvas.width !== Math.round( width * renderer.getPixelRatio() ) || canvas.height !== Math.round( height * renderer.getPixelRatio() ) ) {

		renderer.setSize( width, height, false );
		camera.aspect = width / height;
		camera.updateProjectionMatrix();

	}

	background.exposure = state.exposure;
	background.envRotation = state.envRotation;
	for ( const m of materials ) {

		m.exposure = state.exposure;
		m.envRotation = state.envRotation;

	}

	if ( state.split && model ) {

		// Left half envmap, right half the chosen mode, one camera
		renderer.setScissorTest( true );
		renderer.setScissor( 0, 0, width / 2, height );
		for ( const m of materials ) m.mode = 'envmap';
		renderer.render( scene, camera );
		renderer.setScissor( width / 2, 0, width / 2, height );
		for ( const m of materials ) m.mode = state.mode;
		renderer.render( scene, camera );
		renderer.setScissorTest( false );

	} else {

		renderer.render( scene, camera );

	}

	splitLine.style.display = state.split ? 'block' : 'none';
	splitLine.style.left = `${width / 2 - 1}px`;
	labels.innerHTML = state.split ? `<span style="left:10px">envmap</span><span style="left:${width / 2 + 10}px">${state.mode}</span>` : '';

	if ( firstFrame && ! firstFrame.done && model ) {

		renderer.getContext().finish();
		firstFrame.ms = performance.now() - firstFrame.start;
		firstFrame.done = true;

	}

	const mode = materials[ 0 ]?.effectiveMode;
	if ( ( mode === 'hybrid' || mode === 'raytrace' ) && frameCount % 30 === 0 ) {

		const mesh = model.getObjectByProperty( 'isMesh', true );
		traced = materials[ 0 ].measureTracedShare( renderer, mesh, camera, 256, Math.max( 1, Math.round( 256 * height / width ) ) );

	} else if ( mode !== 'hybrid' && mode !== 'raytrace' ) {

		traced = null;

	}

	frameCount ++;
	const sorted = [ ...frameTimes ].sort( ( a, b ) => a - b );
	const median = sorted[ Math.floor( sorted.length / 2 ) ] ?? 0;
	const fallback = materials.find( ( m ) => m.fallbackReason )?.fallbackReason;
	hud.textContent = [
		`${state.mode}${mode && mode !== state.mode ? ` → ${mode}` : ''}   ${median.toFixed( 1 )} ms/frame (median of ${frameTimes.length})`,
		traced ? `traced share ${( 100 * traced.share ).toFixed( 1 )} % of the object's pixels${mode === 'hybrid' ? ( materials[ 0 ].effectiveHybridFlag === 'conservative' ? ' (direction masks)' : ' (table flag: no masks in the file)' ) : ''}` : '',
		firstFrame?.done ? `load to first frame ${firstFrame.ms.toFixed( 0 )} ms` : '',
		fallback ? `fallback: ${fallback}` : '',
		status,
	].filter( Boolean ).join( '\n' );
	requestAnimationFrame( render );

}

await loadEnvironment( environments[ state.environment ] ?? state.environment, state.environment );
await loadModel( objects[ state.object ] ?? state.object, state.object );
requestAnimationFrame( render );
window.mirrorbakeDemo = { state, materials: () => materials, renderer };

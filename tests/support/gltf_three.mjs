// An independent reader of our glTF files: three.js's GLTFLoader, run by Node.js.
// Usage: node gltf_three.mjs NODE_MODULES FILE FRAME...
// Loads FILE (.glb or .gltf) with GLTFLoader, plays its first animation with an
// AnimationMixer at the key time of each FRAME (index into the animation's keys),
// and prints JSON: {"nodes": [names in glTF node order], "skins": [[joint node indices]],
// "frames": {FRAME: [[x, y, z] world position of every glTF node]}}.
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { pathToFileURL } from "node:url";

const [modules, file, ...frames] = process.argv.slice(2);
const THREE = await import(pathToFileURL(join(modules, "three/build/three.module.js")).href);
const { GLTFLoader } = await import(pathToFileURL(join(modules, "three/examples/jsm/loaders/GLTFLoader.js")).href);

const bytes = readFileSync(file);
const data = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const gltf = await new GLTFLoader().parseAsync(data, "");
const parser = gltf.parser;
const count = parser.json.nodes.length;
const byIndex = new Array(count);
gltf.scene.traverse((object) => {
  const assoc = parser.associations.get(object);
  if (assoc && assoc.nodes !== undefined && byIndex[assoc.nodes] === undefined) byIndex[assoc.nodes] = object;
});
const skins = [];
gltf.scene.traverse((object) => {
  if (object.isSkinnedMesh) skins.push(object.skeleton.bones.map((b) => parser.associations.get(b).nodes));
});
const out = { nodes: parser.json.nodes.map((n) => n.name), skins, frames: {} };
const clip = gltf.animations[0];
const mixer = clip ? new THREE.AnimationMixer(gltf.scene) : null;
if (mixer) {  // played once and held at its end (a repeating clip is back at its start there)
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
}
const v = new THREE.Vector3();
for (const f of frames) {
  if (mixer) mixer.setTime(clip.tracks[0].times[Number(f)]);
  gltf.scene.updateMatrixWorld(true);
  out.frames[f] = byIndex.map((o) => (o ? o.getWorldPosition(v).toArray() : null));
}
console.log(JSON.stringify(out));

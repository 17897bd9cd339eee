// three.js's GLTFLoader reading a glTF file, and its joints' world positions at some frames.
// Shared by gltf_three.mjs (Node.js) and the page tests/support/three.py serves to Chromium.
//
// worldPositions(THREE, GLTFLoader, data, frames): data an ArrayBuffer (.glb or .gltf), frames
// indices into the keys of the first animation. Plays that animation once with an
// AnimationMixer (held at its end) at each frame's key time and returns
// {nodes: [names in glTF node order], skins: [[joint node indices]],
//  frames: {FRAME: [[x, y, z] world position of every glTF node]}}.
export async function worldPositions(THREE, GLTFLoader, data, frames) {
  const gltf = await new GLTFLoader().parseAsync(data, "");
  const parser = gltf.parser;
  const byIndex = new Array(parser.json.nodes.length);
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
  return out;
}

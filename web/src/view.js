// The 3D view: a three.js scene, Z up, a grid at z = 0, the shape's mesh (one material per part),
// its optional edges and its curves. Frames update the buffers in place; the scene is rendered on
// demand, never in a busy loop.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { niceStep } from "./numbers.js";

// Before any object exists: every Object3D (camera, lights) takes Z as up.
THREE.Object3D.DEFAULT_UP.set(0, 0, 1);

// Distinct part colours, by part index.
const PALETTE = [
  0x4e79a7, 0xf28e2b, 0x59a14f, 0xe15759, 0x76b7b2, 0xedc948, 0xb07aa1, 0xff9da7, 0x9c755f, 0xbab0ac,
  0x3f8fd2, 0xc9a227,
];
const HIGHLIGHT_EMISSIVE = 0.45; // fraction of the part's own colour added as glow
const EMPTY_F32 = new Float32Array(0);
const EMPTY_U32 = new Uint32Array(0);
const CLICK_SLOP_PX = 4;

export class ShapeView {
  /** handlers: onHoverPart(name | null), onClickPart(name) */
  constructor(container, handlers) {
    this.container = container;
    this.handlers = handlers;
    this.partNames = []; // part index -> name; materials are indexed the same way
    this.meshMaterials = [];
    this.curveMaterials = [];
    this.highlighted = null;
    this.framed = false;
    this.renderQueued = false;

    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1e2126);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(3, -4, 2.5);
    this.scene.add(this.camera);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x3a3530, 1.6));
    const headlight = new THREE.DirectionalLight(0xffffff, 1.8);
    headlight.position.set(1, 1.5, 0.5); // camera space: above and to the right of the eye
    this.camera.add(headlight);

    this.grid = null;
    this.setGrid(0.1, 40);

    this.mesh = new THREE.Mesh(emptyGeometry(), this.meshMaterials);
    this.mesh.frustumCulled = false; // the bounds change every frame; computing them is wasted work
    this.edges = new THREE.LineSegments(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x111111 }));
    this.edges.frustumCulled = false;
    this.edges.visible = false;
    this.edgesWanted = false;
    this.curves = new THREE.LineSegments(emptyGeometry(), this.curveMaterials);
    this.curves.frustumCulled = false;
    this.scene.add(this.mesh, this.edges, this.curves);

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.requestRender());

    this.raycaster = new THREE.Raycaster();
    this.listenForPicking();
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  // ---- frames ----

  /** The part names of the current program, in order (group `part` may be an index or a name). */
  setParts(names) {
    this.partNames = names.slice();
  }

  /**
   * Applies a decoded frame: arrays missing from it keep their current contents.
   * Renders synchronously so the upload happens now; returns {uploaded, rendered} timestamps.
   */
  applyFrame(header, arrays) {
    const meshGeometry = syncGeometry(this.mesh.geometry, arrays.positions, arrays.triangles);
    const meshReallocated = meshGeometry !== this.mesh.geometry;
    if (meshReallocated) {
      this.mesh.geometry.dispose();
      this.mesh.geometry = meshGeometry;
    }
    this.syncEdges(arrays.edges, meshReallocated);
    const curveGeometry = syncGeometry(this.curves.geometry, arrays.curve_positions, arrays.curve_segments);
    const curvesReallocated = curveGeometry !== this.curves.geometry;
    if (curvesReallocated) {
      this.curves.geometry.dispose();
      this.curves.geometry = curveGeometry;
    }
    // A new geometry starts without groups; a frame without `groups` keeps the last ones.
    if (header.groups || meshReallocated || curvesReallocated) this.applyGroups(header.groups || this.lastGroups || []);
    this.mesh.visible = this.mesh.geometry.index.count > 0;
    this.curves.visible = this.curves.geometry.index.count > 0;

    const uploaded = performance.now();
    this.renderNow();
    this.renderer.getContext().finish();
    return { uploaded, rendered: performance.now() };
  }

  // Edges index the mesh's vertices, so they share its position attribute.
  syncEdges(edges, meshReallocated) {
    const positions = this.mesh.geometry.getAttribute("position");
    const geometry = this.edges.geometry;
    const index = geometry.getIndex();
    if (!meshReallocated && index && (!edges || sameShape(index.array, edges)) && geometry.getAttribute("position")) {
      if (edges) writeInto(index, edges);
    } else {
      const fresh = new THREE.BufferGeometry();
      fresh.setAttribute("position", positions);
      fresh.setIndex(new THREE.BufferAttribute(edges ? edges.slice() : index ? index.array : EMPTY_U32, 1));
      geometry.deleteAttribute("position"); // shared with the mesh: disposing must not free its buffer
      geometry.dispose();
      this.edges.geometry = fresh;
    }
    this.edges.visible = this.edgesWanted && this.edges.geometry.index.count > 0;
  }

  applyGroups(groups) {
    this.lastGroups = groups;
    const mesh = this.mesh.geometry;
    const curves = this.curves.geometry;
    mesh.clearGroups();
    curves.clearGroups();
    let materialCount = Math.max(this.partNames.length, 1);
    for (const group of groups) {
      const index = this.partIndex(group.part);
      materialCount = Math.max(materialCount, index + 1);
      (group.kind === "curve" ? curves : mesh).addGroup(group.start, group.count, index);
    }
    // A mesh with a material array draws nothing without groups: give ungrouped geometry part 0.
    if (mesh.groups.length === 0) mesh.addGroup(0, Infinity, 0);
    if (curves.groups.length === 0) curves.addGroup(0, Infinity, 0);
    this.ensureMaterials(materialCount); // raycasting needs a material for every group
  }

  partIndex(part) {
    if (typeof part === "number") return part;
    let index = this.partNames.indexOf(part);
    if (index < 0) index = this.partNames.push(String(part)) - 1;
    return index;
  }

  ensureMaterials(count) {
    while (this.meshMaterials.length < count) {
      const color = new THREE.Color(PALETTE[this.meshMaterials.length % PALETTE.length]);
      this.meshMaterials.push(new THREE.MeshStandardMaterial({
        color,
        flatShading: true,
        side: THREE.DoubleSide,
        roughness: 0.65,
        metalness: 0.05,
        polygonOffset: true, // keeps the edges visible on top of the faces
        polygonOffsetFactor: 1,
        polygonOffsetUnits: 1,
      }));
      this.curveMaterials.push(new THREE.LineBasicMaterial({ color }));
    }
    this.paintHighlight();
  }

  setEdgesVisible(visible) {
    this.edgesWanted = visible;
    this.edges.visible = visible && this.edges.geometry.index && this.edges.geometry.index.count > 0;
    this.requestRender();
  }

  // ---- highlighting and picking ----

  highlightPart(name) {
    if (name === this.highlighted) return;
    this.highlighted = name;
    this.paintHighlight();
    this.requestRender();
  }

  paintHighlight() {
    const index = this.highlighted === null ? -1 : this.partNames.indexOf(this.highlighted);
    this.meshMaterials.forEach((material, i) => {
      if (i === index) material.emissive.copy(material.color).multiplyScalar(HIGHLIGHT_EMISSIVE);
      else material.emissive.setRGB(0, 0, 0);
    });
    this.curveMaterials.forEach((material, i) => {
      material.color.setHex(PALETTE[i % PALETTE.length]);
      if (i === index) material.color.offsetHSL(0, 0, 0.25);
    });
  }

  listenForPicking() {
    const canvas = this.renderer.domElement;
    let pending = null;
    let down = null;
    canvas.addEventListener("pointermove", (event) => {
      if (event.buttons !== 0) return; // orbiting, not hovering
      const first = pending === null;
      pending = event;
      if (first) {
        requestAnimationFrame(() => {
          this.handlers.onHoverPart(this.partAt(pending));
          pending = null;
        });
      }
    });
    canvas.addEventListener("pointerleave", () => this.handlers.onHoverPart(null));
    canvas.addEventListener("pointerdown", (event) => { down = { x: event.clientX, y: event.clientY }; });
    canvas.addEventListener("pointerup", (event) => {
      if (!down || Math.hypot(event.clientX - down.x, event.clientY - down.y) > CLICK_SLOP_PX) return;
      down = null;
      const part = this.partAt(event);
      if (part !== null) this.handlers.onClickPart(part);
    });
  }

  /** The name of the part under a pointer event, or null: the nearest face or curve hit. */
  partAt(event) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const pointer = new THREE.Vector2(
      ((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1,
    );
    this.raycaster.setFromCamera(pointer, this.camera);
    let best = null;
    if (this.mesh.visible) {
      const hit = this.raycaster.intersectObject(this.mesh, false)[0];
      if (hit && hit.face) best = { distance: hit.distance, part: this.partNames[hit.face.materialIndex] };
    }
    if (this.curves.visible) {
      const geometry = this.curves.geometry;
      if (!geometry.boundingSphere) geometry.computeBoundingSphere();
      // A line has no area: a hit is within 1% of the curves' size of it, in world units.
      this.raycaster.params.Line.threshold = Math.max(geometry.boundingSphere.radius * 0.01, 1e-6);
      const hit = this.raycaster.intersectObject(this.curves, false)[0];
      // `index` is the segment's place in the index array: its group names the part.
      const group = hit && geometry.groups.find((g) => hit.index >= g.start && hit.index < g.start + g.count);
      if (group && (!best || hit.distance < best.distance)) {
        best = { distance: hit.distance, part: this.partNames[group.materialIndex] };
      }
    }
    return best ? best.part ?? null : null;
  }

  /** Where a scene point [x, y, z] is on the page, in client pixels (for tests that hover). */
  screenPoint([x, y, z]) {
    const ndc = new THREE.Vector3(x, y, z).project(this.camera);
    const rect = this.renderer.domElement.getBoundingClientRect();
    return { x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height };
  }

  // ---- camera and rendering ----

  /** Points the camera at the whole shape (done once, for the first program: not on every set). */
  frameShape() {
    const box = new THREE.Box3();
    for (const object of [this.mesh, this.curves]) {
      if (!object.visible) continue;
      object.geometry.computeBoundingBox();
      box.union(object.geometry.boundingBox);
    }
    if (box.isEmpty()) return;
    this.framed = true;
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const radius = Math.max(sphere.radius, 1e-3);
    const distance = (radius / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2))) * 1.15;
    const direction = new THREE.Vector3(0.9, -1.6, 0.9).normalize();
    this.controls.target.copy(sphere.center);
    this.camera.position.copy(sphere.center).addScaledVector(direction, distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    const cell = niceStep(radius / 5);
    this.setGrid(cell, Math.max(20, Math.ceil((radius * 6) / cell / 2) * 2));
    this.requestRender();
  }

  setGrid(cell, divisions) {
    if (this.grid) {
      this.scene.remove(this.grid);
      this.grid.dispose();
    }
    this.grid = new THREE.GridHelper(cell * divisions, divisions, 0x6a7078, 0x3a3f46);
    this.grid.rotation.x = Math.PI / 2; // GridHelper lies in XZ; the ground here is XY
    this.scene.add(this.grid);
  }

  resize() {
    const width = Math.max(this.container.clientWidth, 1);
    const height = Math.max(this.container.clientHeight, 1);
    this.renderer.setSize(width, height);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.renderNow();
  }

  requestRender() {
    if (this.renderQueued) return;
    this.renderQueued = true;
    requestAnimationFrame(() => {
      this.renderQueued = false;
      this.renderNow();
    });
  }

  renderNow() {
    this.renderer.render(this.scene, this.camera);
  }

  // ---- read-outs for the tests ----

  positions() {
    const attribute = this.mesh.geometry.getAttribute("position");
    return new Float32Array(attribute ? attribute.array : 0);
  }

  triangleCount() {
    const index = this.mesh.geometry.getIndex();
    return index ? index.count / 3 : 0;
  }

  visibleParts() {
    const names = new Set();
    for (const geometry of [this.mesh.geometry, this.curves.geometry]) {
      const total = geometry.index ? geometry.index.count : 0;
      for (const group of geometry.groups) {
        if (group.count > 0 && group.start < total) names.add(this.partNames[group.materialIndex]);
      }
    }
    return [...names].filter((name) => name !== undefined);
  }
}

function emptyGeometry() {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(EMPTY_F32, 3));
  geometry.setIndex(new THREE.BufferAttribute(EMPTY_U32, 1));
  return geometry;
}

/**
 * Returns `geometry` updated in place when the new arrays have the current sizes and types, or a new
 * geometry (the caller disposes the old one) when a count changed. Missing arrays keep their data.
 */
function syncGeometry(geometry, positions, index) {
  const oldPositions = geometry.getAttribute("position");
  const oldIndex = geometry.getIndex();
  const fits = (!positions || sameShape(oldPositions.array, positions)) && (!index || sameShape(oldIndex.array, index));
  if (fits) {
    if (positions) writeInto(oldPositions, positions);
    if (index) writeInto(oldIndex, index);
    if (positions || index) {
      geometry.boundingBox = null; // recomputed lazily by raycasting and framing
      geometry.boundingSphere = null;
    }
    return geometry;
  }
  const fresh = new THREE.BufferGeometry();
  const positionAttribute = new THREE.BufferAttribute(positions ? positions.slice() : oldPositions.array, 3);
  positionAttribute.setUsage(THREE.DynamicDrawUsage); // sliders rewrite it often
  fresh.setAttribute("position", positionAttribute);
  fresh.setIndex(new THREE.BufferAttribute(index ? index.slice() : oldIndex.array, 1));
  return fresh;
}

function sameShape(current, incoming) {
  return current.length === incoming.length && current.constructor === incoming.constructor;
}

function writeInto(attribute, array) {
  attribute.array.set(array);
  attribute.needsUpdate = true;
}

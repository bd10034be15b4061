// The parameter panel (lil-gui): one folder per @group, a slider per ranged number, a number field
// for an unranged one, a checkbox per bool and three number fields per vector.
import GUI from "lil-gui";
import { niceStep } from "./numbers.js";

const AXES = ["x", "y", "z"];

export class ParamPanel {
  /** handlers: onInput(name, value) on every change, onFinish(name, value) at the end of a drag */
  constructor(container, handlers) {
    this.container = container;
    this.handlers = handlers;
    this.gui = null;
    this.signature = null;
    this.params = [];
    this.entries = new Map(); // name -> {param, model, controllers}
  }

  /** Shows these parameters; rebuilds the widgets only when the list itself changed. */
  setParams(params) {
    const signature = JSON.stringify(params.map((p) => [p.name, p.type, p.min, p.max, p.group, p.label, p.description, p.widget]));
    this.params = params;
    if (signature === this.signature) {
      for (const param of params) this.showValue(param.name, param.value ?? param.default);
      return false;
    }
    this.signature = signature;
    this.build(params);
    return true;
  }

  build(params) {
    if (this.gui) this.gui.destroy();
    this.entries.clear();
    this.gui = new GUI({ container: this.container, title: "Parameters", injectStyles: false });
    const folders = new Map();
    const folderFor = (group) => {
      if (!group) return this.gui;
      if (!folders.has(group)) folders.set(group, this.gui.addFolder(group));
      return folders.get(group);
    };
    // Ungrouped parameters first, at the top level, then each group's folder in order of appearance.
    const ordered = [...params.filter((p) => !p.group), ...params.filter((p) => p.group)];
    for (const param of ordered) this.addParam(folderFor(param.group), param);
    if (params.length === 0) this.gui.title("Parameters (none)");
  }

  addParam(folder, param) {
    const { name } = param;
    const value = param.value ?? param.default;
    const tooltip = param.description || param.label || name;
    const entry = { param, model: {}, controllers: [] };
    this.entries.set(name, entry);

    if (param.type === "vector") {
      const sub = folder.addFolder(param.label || name);
      sub.domElement.title = tooltip;
      const components = toVector(value);
      const step = niceStep(Math.max(...components.map(Math.abs), 1) / 100);
      AXES.forEach((axis, i) => {
        entry.model[axis] = components[i];
        const controller = sub.add(entry.model, axis).step(step);
        controller.domElement.title = `${tooltip} (${axis})`;
        controller.onChange(() => this.handlers.onInput(name, this.valueOf(name)));
        controller.onFinishChange(() => this.handlers.onFinish(name, this.valueOf(name)));
        entry.controllers.push(controller);
      });
      return;
    }

    entry.model.value = param.type === "bool" ? Boolean(value) : value;
    let controller;
    if (param.type === "bool") {
      controller = folder.add(entry.model, "value");
    } else if (isNumber(param.min) && isNumber(param.max)) {
      controller = folder.add(entry.model, "value", param.min, param.max, stepFor(param));
    } else {
      controller = folder.add(entry.model, "value").step(stepFor(param));
    }
    controller.name(param.label || name);
    controller.domElement.title = tooltip;
    controller.onChange(() => this.handlers.onInput(name, this.valueOf(name)));
    controller.onFinishChange(() => this.handlers.onFinish(name, this.valueOf(name)));
    entry.controllers.push(controller);
  }

  /** The value of one parameter as the protocol carries it (vectors as [x, y, z]). */
  valueOf(name) {
    const entry = this.entries.get(name);
    if (!entry) return undefined;
    if (entry.param.type === "vector") return AXES.map((axis) => entry.model[axis]);
    if (entry.param.type === "int") return Math.round(entry.model.value);
    return entry.model.value;
  }

  /** Updates the widgets to these values without firing any change. */
  setValues(values) {
    for (const [name, value] of Object.entries(values || {})) this.showValue(name, value);
  }

  showValue(name, value) {
    const entry = this.entries.get(name);
    if (!entry || value === undefined || value === null) return;
    if (entry.param.type === "vector") {
      toVector(value).forEach((component, i) => { entry.model[AXES[i]] = component; });
    } else {
      entry.model.value = entry.param.type === "bool" ? Boolean(value) : value;
    }
    for (const controller of entry.controllers) controller.updateDisplay();
  }

  /** Drives a parameter as if its widget moved (the test hook setParam); false if there is none. */
  input(name, value, { finish = false } = {}) {
    if (!this.entries.has(name)) return false;
    this.showValue(name, value);
    this.handlers.onInput(name, this.valueOf(name));
    if (finish) this.handlers.onFinish(name, this.valueOf(name));
    return true;
  }

  defaults() {
    return Object.fromEntries(this.params.map((p) => [p.name, p.default]));
  }
}

function isNumber(value) {
  return typeof value === "number" && Number.isFinite(value);
}

function toVector(value) {
  if (Array.isArray(value)) return AXES.map((_, i) => Number(value[i]) || 0);
  if (value && typeof value === "object") return AXES.map((axis) => Number(value[axis]) || 0);
  return [0, 0, 0];
}

/** int: 1; float: a round step near a thousandth of the range (or a hundredth of the default). */
function stepFor(param) {
  if (param.type === "int") return 1;
  if (isNumber(param.min) && isNumber(param.max) && param.max > param.min) return niceStep((param.max - param.min) / 1000);
  const size = Math.abs(Number(param.default) || 0);
  return size > 0 ? niceStep(size / 100) : 0.01;
}

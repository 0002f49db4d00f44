// Track viewer: pick a track, replay it (with the other simulator and another method on the same seed).
(function () {
  const $ = (id) => document.getElementById(id);
  const catalogue = LARL.catalogue || [];
  const state = { main: null, otherSim: null, otherMethod: null, frame: 0, timer: null, plot: null };
  const unique = (values) => Array.from(new Set(values));

  function fill(select, values, keep) {
    const previous = keep ? select.value : null;
    select.innerHTML = "";
    values.forEach((v) => { const o = document.createElement("option"); o.value = o.textContent = v; select.appendChild(o); });
    if (previous !== null && values.map(String).includes(previous)) select.value = previous;
  }
  function matching(sim, method, scenario) {
    return catalogue.filter((e) => (sim === undefined || e.sim === sim) && (method === undefined || e.method === method)
      && (scenario === undefined || e.scenario === scenario));
  }
  function refreshPickers(entry) {
    fill($("pick-sim"), unique(catalogue.map((e) => e.sim)));
    $("pick-sim").value = entry.sim;
    fill($("pick-method"), unique(matching(entry.sim).map((e) => e.method)));
    $("pick-method").value = entry.method;
    fill($("pick-scenario"), unique(matching(entry.sim, entry.method).map((e) => e.scenario)));
    $("pick-scenario").value = entry.scenario;
    const seeds = matching(entry.sim, entry.method, entry.scenario);
    fill($("pick-seed"), seeds.map((e) => e.index));
    Array.from($("pick-seed").options).forEach((o, i) => {
      const e = seeds[i];
      o.textContent = `${e.index} (seed ${e.seed}${e.success ? "" : ", failed: " + e.failure_class})`;
    });
    $("pick-seed").value = String(entry.index);
    const others = catalogue.filter((e) => e.sim === entry.sim && e.scenario === entry.scenario && e.index === entry.index
      && e.method !== entry.method);
    fill($("pick-other-method"), ["(none)", ...others.map((e) => e.method)], true);
  }
  function pickedEntry() {
    return catalogue.find((e) => e.sim === $("pick-sim").value && e.method === $("pick-method").value
      && e.scenario === $("pick-scenario").value && String(e.index) === $("pick-seed").value);
  }

  function caption(track, what) {
    if (!track) return `${what}: not carried in the site`;
    const outcome = track.success ? "success" : `failed (${track.failure}, ${track.failure_class}) at ${LARL.failureTime(track).toFixed(1)} s`;
    return `${what}: ${track.sim} · ${track.method} · ${track.scenario} · track ${track.index} (seed ${track.seed}) · ${outcome}`;
  }
  function blank(canvas, text) {
    const ctx = canvas.getContext("2d");
    ctx.fillStyle = "#5f6368"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#fff"; ctx.font = "13px system-ui, sans-serif"; ctx.fillText(text, 10, 20);
  }

  function render() {
    const main = state.main, k = state.frame;
    if (!main) return;
    LARL.draw($("main"), main, k);
    [["other-sim", state.otherSim, "no run of the other simulator on this seed"],
     ["other-method", state.otherMethod, "choose a method to compare"]].forEach(([id, track, text]) => {
      if (track) LARL.draw($(id), track, Math.min(k, track.x.length - 1)); else blank($(id), text);
    });
    $("time").value = k;
    $("clock").dataset.frame = k;
    $("clock").textContent = `t = ${main.time[k].toFixed(1)} s (step ${k + 1} of ${main.x.length})`;
    if (state.plot) state.plot.setCursor({ left: state.plot.valToPos(main.time[k], "x"), top: 10 });
  }
  function setFrame(k) {
    state.frame = Math.max(0, Math.min(k, state.main.x.length - 1));
    render();
  }

  function buildPlot(track) {
    $("plots").innerHTML = "";
    const failure = LARL.failureTime(track);
    const marker = { hooks: { draw: [(u) => {
      if (failure === null) return;
      const x = u.valToPos(failure, "x", true), ctx = u.ctx;
      ctx.save(); ctx.strokeStyle = "#d62728"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x, u.bbox.top); ctx.lineTo(x, u.bbox.top + u.bbox.height); ctx.stroke(); ctx.restore();
    }] } };
    const options = {
      width: 760, height: 240, plugins: [marker], scales: { x: { time: false } },
      series: [{ label: "t [s]" }, { label: "speed [m/s]", stroke: "#1f77b4" },
        { label: "acceleration [m/s²]", stroke: "#2ca02c" }, { label: "slack lon", stroke: "#9467bd" },
        { label: "slack lat", stroke: "#8c564b" }],
      axes: [{ label: "time [s]" }, {}],
    };
    state.plot = new uPlot(options, [track.time, track.speed, track.acceleration, track.slack_lon, track.slack_lat],
      $("plots"));
  }

  async function open(key) {
    const entry = LARL.entry(key);
    if (!entry) return;
    stop();
    refreshPickers(entry);
    const main = await LARL.load(key);
    const otherSimEntry = catalogue.find((e) => e.sim !== entry.sim && e.method === entry.method
      && e.scenario === entry.scenario && e.index === entry.index);
    const methodName = $("pick-other-method").value;
    const otherMethodEntry = catalogue.find((e) => e.sim === entry.sim && e.method === methodName
      && e.scenario === entry.scenario && e.index === entry.index);
    state.main = main;
    state.otherSim = otherSimEntry ? await LARL.load(otherSimEntry.key) : null;
    state.otherMethod = otherMethodEntry ? await LARL.load(otherMethodEntry.key) : null;
    $("time").max = main.x.length - 1;
    $("main-caption").textContent = caption(main, "Track");
    $("other-sim-caption").textContent = caption(state.otherSim, "Other simulator, same seed");
    $("other-method-caption").textContent = state.otherMethod ? caption(state.otherMethod, "Other method, same seed")
      : "Other method: none chosen";
    const failure = LARL.failureTime(main), markerEl = $("failure-marker"), sliderMark = $("slider-failure");
    if (failure === null) {
      markerEl.hidden = true; delete markerEl.dataset.time; sliderMark.style.display = "none";
    } else {
      markerEl.hidden = false;
      markerEl.dataset.time = failure;
      markerEl.textContent = `failure: ${main.failure} (${main.failure_class}) at t = ${failure.toFixed(1)} s`;
      sliderMark.style.display = "block";
      sliderMark.style.left = `${(100 * main.failure_step) / Math.max(1, main.x.length - 1)}%`;
    }
    buildPlot(main);
    history.replaceState(null, "", "#" + key);
    document.body.dataset.loaded = key;
    setFrame(0);
  }

  function stop() {
    if (state.timer) clearInterval(state.timer);
    state.timer = null;
    $("play").textContent = "Play";
  }
  function play() {
    if (state.timer) { stop(); return; }
    if (state.frame >= state.main.x.length - 1) setFrame(0);
    const speed = parseFloat($("speed").value), dt = state.main.dt * 1000 / speed;
    state.timer = setInterval(() => {
      if (state.frame >= state.main.x.length - 1) { stop(); return; }
      setFrame(state.frame + 1);
    }, dt);
    $("play").textContent = "Pause";
  }

  $("play").addEventListener("click", play);
  $("step").addEventListener("click", () => { stop(); setFrame(state.frame + 1); });
  $("step-back").addEventListener("click", () => { stop(); setFrame(state.frame - 1); });
  $("speed").addEventListener("change", () => { if (state.timer) { stop(); play(); } });
  $("time").addEventListener("input", () => { stop(); setFrame(parseInt($("time").value, 10)); });
  ["pick-sim", "pick-method", "pick-scenario"].forEach((id) => $(id).addEventListener("change", () => {
    const sim = $("pick-sim").value;
    const methods = unique(matching(sim).map((e) => e.method));
    const method = methods.includes($("pick-method").value) ? $("pick-method").value : methods[0];
    const scenarios = unique(matching(sim, method).map((e) => e.scenario));
    const scenario = scenarios.includes($("pick-scenario").value) ? $("pick-scenario").value : scenarios[0];
    const entry = matching(sim, method, scenario).find((e) => String(e.index) === $("pick-seed").value)
      || matching(sim, method, scenario)[0];
    if (entry) open(entry.key);
  }));
  $("pick-seed").addEventListener("change", () => { const e = pickedEntry(); if (e) open(e.key); });
  $("pick-other-method").addEventListener("change", () => { if (state.main) open(state.main.key); });

  const start = decodeURIComponent(location.hash.slice(1));
  const first = LARL.entry(start) || catalogue.find((e) => !e.success) || catalogue[0];
  if (first) open(first.key); else $("main-caption").textContent = "No tracks in the site.";
})();

// Failure gallery: failed tracks per simulator, method and scenario, grouped by failure class.
(function () {
  const root = document.getElementById("gallery");
  const failed = (LARL.catalogue || []).filter((e) => !e.success);
  if (!failed.length) { root.textContent = "No failed track in the carried runs."; return; }
  const groups = {};
  failed.forEach((e) => {
    const key = `${e.sim} · ${e.method} · ${e.scenario}`;
    ((groups[key] = groups[key] || {})[e.failure_class || "unclassified"] =
      groups[key][e.failure_class || "unclassified"] || []).push(e);
  });
  Object.keys(groups).sort().forEach((name) => {
    const section = document.createElement("section");
    section.className = "gallery-group";
    section.innerHTML = `<h2>${name}</h2>`;
    Object.keys(groups[name]).sort().forEach((cls) => {
      const heading = document.createElement("h3");
      heading.textContent = `${cls} (${groups[name][cls].length})`;
      section.appendChild(heading);
      groups[name][cls].forEach((entry) => {
        const link = document.createElement("a");
        link.className = "thumb";
        link.href = `viewer.html#${entry.key}`;
        const canvas = document.createElement("canvas");
        canvas.width = 220; canvas.height = 70;
        canvas.setAttribute("role", "img");
        canvas.setAttribute("aria-label", `track ${entry.index} at its failure`);
        link.appendChild(canvas);
        link.appendChild(document.createTextNode(`track ${entry.index} · ${entry.failure_time.toFixed(1)} s`));
        section.appendChild(link);
        LARL.load(entry.key).then((track) => LARL.draw(canvas, track, track.failure_step, 25, 45));
      });
    });
    root.appendChild(section);
  });
})();

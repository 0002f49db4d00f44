// Sortable tables: click a header to sort by that column (numbers by value, text alphabetically).
(function () {
  function cellValue(row, column) {
    const text = row.children[column].textContent.trim();
    const number = parseFloat(text.replace(/^[+]/, ""));
    return Number.isNaN(number) ? text.toLowerCase() : number;
  }
  function sortBy(table, column, header) {
    const body = table.tBodies[0];
    const ascending = header.getAttribute("aria-sort") !== "ascending";
    table.querySelectorAll("th").forEach((th) => th.removeAttribute("aria-sort"));
    header.setAttribute("aria-sort", ascending ? "ascending" : "descending");
    const rows = Array.from(body.rows);
    rows.sort((a, b) => {
      const x = cellValue(a, column), y = cellValue(b, column);
      const order = typeof x === typeof y ? (x < y ? -1 : x > y ? 1 : 0) : (typeof x === "number" ? -1 : 1);
      return ascending ? order : -order;
    });
    rows.forEach((row) => body.appendChild(row));
  }
  document.querySelectorAll("table.sortable").forEach((table) => {
    table.querySelectorAll("thead th").forEach((header, column) => {
      header.tabIndex = 0;
      header.addEventListener("click", () => sortBy(table, column, header));
      header.addEventListener("keydown", (e) => { if (e.key === "Enter") sortBy(table, column, header); });
    });
  });
})();

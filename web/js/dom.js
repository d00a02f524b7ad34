// What the pages share for the document: the message line and table cells.

// The page's message line: an error or a note, replacing the one before.
export function messageLine(element) {
  const show = (kind, text) => {
    element.className = `message ${kind}`;
    element.textContent = text;
  };
  return {
    error: (text) => show('error', text),
    info: (text) => show('info', text),
    clear: () => {
      element.textContent = '';
    },
  };
}

export function cell(value, className = '') {
  const td = document.createElement('td');
  td.textContent = value;
  if (className) td.className = className;
  return td;
}

// The dashboard's upload form: a new session with the chosen settings, then its recording (two
// CSV files, or one file in another format). A failed upload deletes the session it created.

import {api} from './api.js';

// `uploaded(id, message)` is called with the new session once it is processed.
export function wireUploadForm(form, messages, uploaded) {
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    const data = new FormData(form);
    const chosen = (name) => {
      const file = data.get(name);
      return file instanceof File && file.size > 0 ? file : null;
    };
    const single = chosen('recording');
    const accel = single ?? chosen('accelerometer');
    const gyro = single ? null : chosen('gyroscope');
    const hasGyro = single !== null || gyro !== null;  // other formats say themselves
    if (!accel) {
      messages.error('Choose an accelerometer file (t,x,y,z CSV), or one recording file.');
      return;
    }
    const settings = {mode: data.get('mode'), gyroscope: hasGyro};
    const stepLength = Number(data.get('step_length_m'));
    if (data.get('step_length_m') !== '' && Number.isFinite(stepLength)) {
      settings.step_length_m = stepLength;
    }
    if (data.get('calibration')) settings.calibration = {preset: data.get('calibration')};
    const query = new URLSearchParams();
    for (const name of single ? ['format'] : ['columns', 'time_unit', 'skip_lines']) {
      if (data.get(name)) query.set(name, data.get(name));
    }
    const button = form.querySelector('button[type=submit]');
    button.disabled = true;
    messages.info(`Uploading ${accel.name}${gyro ? ` and ${gyro.name}` : ''}…`);
    let id = null;
    try {
      const body = {name: data.get('name') || accel.name, settings};
      if (data.get('device_id')) body.device_id = data.get('device_id');
      id = (await api.createSession(body)).id;
      const files = new FormData();
      if (single) {
        files.append('recording', single, single.name);
      } else {
        files.append('accelerometer', accel, accel.name);
        if (gyro) files.append('gyroscope', gyro, gyro.name);
      }
      const result = await api.uploadRecording(id, files, query.size ? `?${query}` : '');
      uploaded(id, `Processed ${accel.name}: ${result.summary.steps} steps, ` +
                   `${result.summary.distance_m.toFixed(2)} m`);
    } catch (error) {
      messages.error(`Upload failed: ${error.message}`);
      if (id) api.deleteSession(id).catch(() => {});  // no empty session left behind
    } finally {
      button.disabled = false;
    }
  });
}

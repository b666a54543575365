//! Safetensors files of named tch tensors with a string-map header: the
//! format of checkpoints and of the dataset cache (PyTorch opens both with
//! `safetensors.torch.load_file`, the header with `safe_open(..).metadata()`).
//! Files are written to a temporary name and renamed, so a crash never leaves
//! a half-written file under the final name.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use tch::{Kind, Tensor};

use crate::error::{LearnError, Result};

fn ck(path: &Path, reason: impl ToString) -> LearnError {
    LearnError::Checkpoint {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

fn dtype(kind: Kind) -> Option<Dtype> {
    Some(match kind {
        Kind::Float => Dtype::F32,
        Kind::Double => Dtype::F64,
        Kind::Int64 => Dtype::I64,
        Kind::Uint8 => Dtype::U8,
        Kind::Bool => Dtype::BOOL,
        _ => return None,
    })
}

fn kind(dtype: Dtype) -> Option<Kind> {
    Some(match dtype {
        Dtype::F32 => Kind::Float,
        Dtype::F64 => Kind::Double,
        Dtype::I64 => Kind::Int64,
        Dtype::U8 => Kind::Uint8,
        Dtype::BOOL => Kind::Bool,
        _ => return None,
    })
}

/// The raw little-endian bytes of a tensor (copied to the CPU).
pub fn tensor_bytes(t: &Tensor) -> Vec<u8> {
    let t = t.to_device(tch::Device::Cpu).contiguous();
    let n = t.numel();
    let mut buf = vec![0u8; n * t.kind().elt_size_in_bytes()];
    t.copy_data_u8(&mut buf, n);
    buf
}

/// Writes `tensors` (sorted by name) and `metadata` to `path` atomically.
pub fn write(
    path: &Path,
    tensors: &BTreeMap<String, Tensor>,
    metadata: &BTreeMap<String, String>,
) -> Result<()> {
    let mut owned = Vec::with_capacity(tensors.len());
    for (name, t) in tensors {
        let dt = dtype(t.kind())
            .ok_or_else(|| ck(path, format!("{name}: unsupported kind {:?}", t.kind())))?;
        let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
        owned.push((name.clone(), dt, shape, tensor_bytes(t)));
    }
    let views: Vec<(String, TensorView<'_>)> = owned
        .iter()
        .map(|(n, dt, shape, bytes)| {
            TensorView::new(*dt, shape.clone(), bytes)
                .map(|v| (n.clone(), v))
                .map_err(|e| ck(path, e))
        })
        .collect::<Result<_>>()?;
    let meta: HashMap<String, String> = metadata.clone().into_iter().collect();
    let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| ck(path, e))?;
    write_atomic(path, &bytes)
}

/// Opens `path` for appending, creating it (the JSON-lines logs:
/// `RUN/metrics.jsonl`, `OUT/tasks.jsonl`).
pub fn open_append(path: &Path) -> Result<std::fs::File> {
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(crate::error::io(path))
}

/// Writes `bytes` to `path` through a temporary file beside it and a rename,
/// so readers see the old file or the new one, never a part.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    let io = |source| LearnError::Io {
        path: tmp.clone(),
        source,
    };
    {
        use std::io::Write as _;
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(bytes).map_err(io)?;
        // On disk before the rename, so a crash cannot leave an empty file
        // under the final name.
        f.sync_all().map_err(io)?;
    }
    std::fs::rename(&tmp, path).map_err(|source| LearnError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Reads every tensor (on the CPU) and the metadata of `path`.
pub fn read(path: &Path) -> Result<(BTreeMap<String, Tensor>, BTreeMap<String, String>)> {
    let bytes = std::fs::read(path).map_err(|source| LearnError::Io {
        path: path.to_owned(),
        source,
    })?;
    let unreadable = |e: safetensors::SafeTensorError| {
        ck(
            path,
            format!(
                "not a readable safetensors file ({} bytes; truncated, or another format): {e}",
                bytes.len()
            ),
        )
    };
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).map_err(unreadable)?;
    let metadata: BTreeMap<String, String> = header
        .metadata()
        .as_ref()
        .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
        .unwrap_or_default();
    let st = safetensors::SafeTensors::deserialize(&bytes).map_err(unreadable)?;
    let mut tensors = BTreeMap::new();
    for (name, view) in st.tensors() {
        let k = kind(view.dtype()).ok_or_else(|| {
            ck(
                path,
                format!("{name}: unsupported dtype {:?}", view.dtype()),
            )
        })?;
        let shape: Vec<i64> = view.shape().iter().map(|&d| d as i64).collect();
        let t = Tensor::f_from_data_size(view.data(), &shape, k).map_err(|e| ck(path, e))?;
        tensors.insert(name, t);
    }
    Ok((tensors, metadata))
}

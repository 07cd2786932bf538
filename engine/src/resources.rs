//! A type-keyed store of resources shared between systems (clock, neighbour lists, statistics).

use std::any::{Any, TypeId};
use std::collections::HashMap;

/// One value per type. Systems look resources up by type; a plugin may add its own types.
#[derive(Default)]
pub struct Resources {
    map: HashMap<TypeId, Box<dyn Any + Send + Sync>>,
}

impl Resources {
    pub fn insert<T: Any + Send + Sync>(&mut self, value: T) {
        self.map.insert(TypeId::of::<T>(), Box::new(value));
    }

    pub fn get<T: Any + Send + Sync>(&self) -> Option<&T> {
        self.map
            .get(&TypeId::of::<T>())
            .and_then(|b| b.downcast_ref())
    }

    pub fn get_mut<T: Any + Send + Sync>(&mut self) -> Option<&mut T> {
        self.map
            .get_mut(&TypeId::of::<T>())
            .and_then(|b| b.downcast_mut())
    }

    /// The resource of type T, inserting `T::default()` first if there is none.
    pub fn get_or_default<T: Any + Send + Sync + Default>(&mut self) -> &mut T {
        self.map
            .entry(TypeId::of::<T>())
            .or_insert_with(|| Box::new(T::default()))
            .downcast_mut()
            .expect("resource map holds the type it is keyed by")
    }

    /// The resource of type T; panics with the type's name if a plugin forgot to insert it.
    pub fn expect<T: Any + Send + Sync>(&self) -> &T {
        self.get()
            .unwrap_or_else(|| panic!("resource {} missing", std::any::type_name::<T>()))
    }

    pub fn expect_mut<T: Any + Send + Sync>(&mut self) -> &mut T {
        self.get_mut()
            .unwrap_or_else(|| panic!("resource {} missing", std::any::type_name::<T>()))
    }

    pub fn contains<T: Any + Send + Sync>(&self) -> bool {
        self.map.contains_key(&TypeId::of::<T>())
    }

    pub fn remove<T: Any + Send + Sync>(&mut self) -> Option<T> {
        self.map
            .remove(&TypeId::of::<T>())
            .and_then(|b| b.downcast().ok())
            .map(|b| *b)
    }
}

pub mod scen;
